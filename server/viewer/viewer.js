// yubi's live viewer (docs/viewer.md): the 3-D view, the camera views and the health panel, fed by
// the service's WebSocket at /ws. The page asks for the next frame when it has drawn one.
'use strict';

const params = new URLSearchParams(location.search);
let token = params.get('token') || sessionStorage.getItem('yubi-token') || '';

// What the page shows, for a look from the console (and for the tests).
const state = {
  connected: false, refused: false, hello: null, frame: -1, framesDrawn: 0, markersShown: 0,
  filledShown: 0, unlabeledShown: 0, frustums: 0, views: 0, status: null, paused: false,
  replies: [], errors: [], webgl: true, images: {},
};
window.yubiViewer = state;

const $ = (id) => document.getElementById(id);
const TRAIL_NS = 3e9;  // fingertip trails: the last 3 s
let ws = null;

function labelColor(i, n) {
  return new THREE.Color().setHSL((i / Math.max(1, n)) * 0.85, 0.85, 0.55);
}
function cssColor(i, n) {
  return i < 0 ? '#999' : '#' + labelColor(i, n).getHexString();
}

// ---------------------------------------------------------------- 3-D view
const view = { scene: null, camera: null, renderer: null, controls: null, markers: [], filled: [],
  joints: [], bones: null, unlabeled: null, trails: {}, centred: false };

function setup3d(hello) {
  const host = $('view3d');
  try {
    view.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    state.webgl = false;
    host.insertAdjacentHTML('beforeend', '<p>no WebGL in this browser: no 3-D view</p>');
    return;
  }
  const w = host.clientWidth, h = host.clientHeight;
  view.renderer.setSize(w, h);
  view.renderer.setClearColor(0x101215);
  host.appendChild(view.renderer.domElement);
  view.scene = new THREE.Scene();
  view.camera = new THREE.PerspectiveCamera(45, w / h, 1, 50000);
  view.controls = new THREE.OrbitControls(view.camera, view.renderer.domElement);
  view.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
  const light = new THREE.DirectionalLight(0xffffff, 0.6);
  light.position.set(300, 1000, 500);
  view.scene.add(light);
  view.scene.add(new THREE.GridHelper(1000, 20, 0x556070, 0x2a3038));  // 50 mm squares, Y up
  view.scene.add(new THREE.AxesHelper(150));                           // X red, Y green, Z blue

  // Camera frustums from the rig (cam_from_world: x_cam = R x_world + t).
  const centres = [];
  for (const c of hello.rig.cameras) {
    const R = new THREE.Matrix3().set(...c.rotation);
    const Rt = R.clone().transpose();
    const t = new THREE.Vector3(...c.translation);
    const toWorld = (p) => p.sub(t).applyMatrix3(Rt);
    const centre = toWorld(new THREE.Vector3(0, 0, 0));
    centres.push(centre);
    const [fx, fy, cx, cy] = c.intrinsics;
    const d = 120;  // mm: the frustum's drawn depth
    const corners = [[0, 0], [c.width, 0], [c.width, c.height], [0, c.height]].map(
        ([u, v]) => toWorld(new THREE.Vector3((u - cx) / fx * d, (v - cy) / fy * d, d)));
    const pts = [];
    for (let i = 0; i < 4; ++i) pts.push(centre, corners[i], corners[i], corners[(i + 1) % 4]);
    const g = new THREE.BufferGeometry().setFromPoints(pts);
    view.scene.add(new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0x88aacc })));
    const sprite = textSprite(c.name);
    sprite.position.copy(centre).add(new THREE.Vector3(0, 25, 0));
    view.scene.add(sprite);
    state.frustums++;
  }
  // Looking at the volume from behind and above the cameras' centre.
  const mid = new THREE.Vector3();
  centres.forEach((c) => mid.add(c));
  if (centres.length) mid.divideScalar(centres.length);
  let radius = 600;
  centres.forEach((c) => { radius = Math.max(radius, c.distanceTo(mid)); });
  view.camera.position.set(mid.x + radius * 1.2, mid.y + radius * 1.0, mid.z + radius * 1.4);
  view.controls.target.copy(mid);
  view.controls.update();

  const labels = hello.marker_set.markers;
  const sphere = new THREE.SphereBufferGeometry(5, 16, 12);
  const ring = new THREE.SphereBufferGeometry(8, 10, 8);
  labels.forEach((m, i) => {
    const color = labelColor(i, labels.length);
    const mesh = new THREE.Mesh(sphere, new THREE.MeshLambertMaterial({ color }));
    mesh.visible = false;
    view.scene.add(mesh);
    view.markers.push(mesh);
    // A marker the model (or gap filling) filled: the same colour inside a wire cage.
    const cage = new THREE.Mesh(ring, new THREE.MeshBasicMaterial({ color, wireframe: true }));
    cage.visible = false;
    view.scene.add(cage);
    view.filled.push(cage);
  });
  $('legend').innerHTML = labels.map((m, i) =>
      `<span style="color:${cssColor(i, labels.length)}">● ${m.label}</span>`).join('') +
      '<span style="color:#999">● unlabelled</span><span style="color:#eee">□ model joint</span>';
  const bones = new THREE.BufferGeometry();
  bones.setAttribute('position', new THREE.Float32BufferAttribute(
      new Float32Array(hello.marker_set.segments.length * 6), 3));
  view.bones = new THREE.LineSegments(bones, new THREE.LineBasicMaterial({ color: 0xdddddd }));
  view.scene.add(view.bones);
  const un = new THREE.BufferGeometry();
  un.setAttribute('position', new THREE.Float32BufferAttribute(new Float32Array(3 * 256), 3));
  un.setDrawRange(0, 0);
  view.unlabeled = new THREE.Points(un, new THREE.PointsMaterial(
      { color: 0x999999, size: 6, sizeAttenuation: false }));
  view.scene.add(view.unlabeled);
  const cube = new THREE.BoxBufferGeometry(7, 7, 7);
  for (let i = 0; i < 8; ++i) {
    const j = new THREE.Mesh(cube, new THREE.MeshBasicMaterial({ color: 0xeeeeee, wireframe: true }));
    j.visible = false;
    view.scene.add(j);
    view.joints.push(j);
  }
  window.addEventListener('resize', () => {
    const w2 = host.clientWidth, h2 = host.clientHeight;
    view.renderer.setSize(w2, h2);
    view.camera.aspect = w2 / h2;
    view.camera.updateProjectionMatrix();
  });
}

function textSprite(text) {
  const c = document.createElement('canvas');
  c.width = 128;
  c.height = 32;
  const g = c.getContext('2d');
  g.fillStyle = '#bcd';
  g.font = '22px sans-serif';
  g.fillText(text, 4, 24);
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(c) }));
  s.scale.set(80, 20, 1);
  return s;
}

function draw3d(f) {
  if (!view.renderer) return;
  const labels = state.hello.marker_set.markers;
  const pos = {};
  view.markers.forEach((m) => { m.visible = false; });
  view.filled.forEach((m) => { m.visible = false; });
  let shown = 0, filled = 0;
  for (const m of f.markers) {
    const i = labels.findIndex((l) => l.label === m.label);
    if (i < 0) continue;
    pos[i] = new THREE.Vector3(...m.pos);
    view.markers[i].position.copy(pos[i]);
    view.markers[i].visible = true;
    shown++;
    if (m.filled) {
      view.filled[i].position.copy(pos[i]);
      view.filled[i].visible = true;
      filled++;
    }
  }
  state.markersShown = shown;
  state.filledShown = filled;
  if (!view.centred && shown) {
    // The first hand seen: the view looks at it from the front, above, at arm's length.
    const c = new THREE.Vector3();
    Object.values(pos).forEach((p) => c.add(p));
    c.divideScalar(shown);
    view.controls.target.copy(c);
    view.camera.position.copy(c).add(new THREE.Vector3(220, 260, 420));
    view.centred = true;
  }
  const b = view.bones.geometry.attributes.position;
  state.hello.marker_set.segments.forEach(([a, c], k) => {
    const pa = pos[a] || pos[c], pc = pos[c] || pos[a];
    const p = pa && pc ? [pa, pc] : [new THREE.Vector3(), new THREE.Vector3()];
    b.setXYZ(2 * k, p[0].x, p[0].y, p[0].z);
    b.setXYZ(2 * k + 1, p[1].x, p[1].y, p[1].z);
  });
  b.needsUpdate = true;
  const u = view.unlabeled.geometry.attributes.position;
  const n = Math.min(f.unlabeled.length, 256);
  for (let i = 0; i < n; ++i) u.setXYZ(i, ...f.unlabeled[i].pos);
  u.needsUpdate = true;
  view.unlabeled.geometry.setDrawRange(0, n);
  state.unlabeledShown = n;
  view.joints.forEach((j) => { j.visible = false; });
  (f.joints || []).forEach((j, k) => {
    if (!j.model_pos || k >= view.joints.length) return;
    view.joints[k].position.set(...j.model_pos);
    view.joints[k].visible = true;
  });
  // Fingertip trails.
  for (const [tip, t] of Object.entries(f.fingertips || {})) {
    let trail = view.trails[tip];
    if (!trail) {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(new Float32Array(3 * 1024), 3));
      const i = labels.findIndex((l) => l.label === tip);
      trail = view.trails[tip] = { points: [], line: new THREE.Line(g, new THREE.LineBasicMaterial(
          { color: labelColor(Math.max(0, i), labels.length) })) };
      view.scene.add(trail.line);
    }
    trail.points.push([f.timestamp_ns, t.pos]);
  }
  for (const trail of Object.values(view.trails)) {
    while (trail.points.length &&
           (f.timestamp_ns - trail.points[0][0] > TRAIL_NS || trail.points.length > 1024))
      trail.points.shift();
    const a = trail.line.geometry.attributes.position;
    trail.points.forEach(([, p], i) => a.setXYZ(i, p[0], p[1], p[2]));
    a.needsUpdate = true;
    trail.line.geometry.setDrawRange(0, trail.points.length);
  }
  view.controls.update();
  view.renderer.render(view.scene, view.camera);
}

// ---------------------------------------------------------------- camera views
const views = [];
window.yubiViewerViews = views;

function setupViews(hello) {
  const host = $('views');
  host.innerHTML = '';
  for (const c of hello.rig.cameras) {
    const div = document.createElement('div');
    div.className = 'view';
    const canvas = document.createElement('canvas');
    const scale = Math.max(1, c.width / 600);
    canvas.width = Math.round(c.width / scale);
    canvas.height = Math.round(c.height / scale);
    div.appendChild(canvas);
    div.insertAdjacentHTML('beforeend', `<span class="name">${c.name}</span><span class="sees"></span>`);
    const index = views.length;
    const vw = { canvas, scale, sees: div.querySelector('.sees'), seen: '', count: 0, img: null, on: false };
    if (hello.images) {
      // The camera's grey image, on request: a few a second, drawn under the blobs.
      const b = document.createElement('button');
      b.className = 'image';
      b.textContent = 'image';
      b.title = "show this camera's grey image (for aiming and exposure)";
      b.onclick = () => {
        vw.on = !vw.on;
        b.classList.toggle('on', vw.on);
        if (!vw.on) vw.img = null;
        send({ cmd: 'image', camera: index, on: vw.on });
      };
      div.appendChild(b);
    }
    host.appendChild(div);
    views.push(vw);
  }
  state.views = views.length;
}

function drawViews(f, v) {
  const labels = state.hello.marker_set.markers;
  v.forEach((cam, c) => {
    const vw = views[c];
    if (!vw) return;
    const g = vw.canvas.getContext('2d');
    g.fillStyle = cam ? '#000' : '#300';
    g.fillRect(0, 0, vw.canvas.width, vw.canvas.height);
    if (vw.img && cam) {
      g.drawImage(vw.img, 0, 0, vw.canvas.width, vw.canvas.height);
      g.globalAlpha = 0.6;  // the blobs over the image, the image still seen through them
    }
    if (!cam) {
      vw.sees.textContent = 'no frame in this set';
      return;
    }
    const s = 1 / vw.scale;
    g.fillStyle = '#eee';
    for (let i = 0; i + 2 < cam.blobs.length; i += 3) {
      const r = Math.max(1.5, Math.sqrt(cam.blobs[i + 2] / Math.PI) * s);
      g.beginPath();
      g.arc(cam.blobs[i] * s, cam.blobs[i + 1] * s, r, 0, 2 * Math.PI);
      g.fill();
    }
    g.globalAlpha = 1;
    const seen = [];
    for (let i = 0; i + 3 < cam.proj.length; i += 4) {
      const x = cam.proj[i] * s, y = cam.proj[i + 1] * s, l = cam.proj[i + 2], saw = cam.proj[i + 3];
      g.strokeStyle = cssColor(l, labels.length);
      g.globalAlpha = saw ? 1 : 0.45;
      g.setLineDash(saw ? [] : [2, 2]);
      g.beginPath();
      g.moveTo(x - 6, y); g.lineTo(x + 6, y); g.moveTo(x, y - 6); g.lineTo(x, y + 6);
      g.stroke();
      if (saw && l >= 0) seen.push(labels[l].label);
    }
    g.globalAlpha = 1;
    g.setLineDash([]);
    vw.count = seen.length;
    const text = 'sees ' + (seen.length ? seen.join(' ') : 'no marker');
    if (text !== vw.seen) vw.sees.textContent = vw.seen = text;
  });
}

// ---------------------------------------------------------------- health
const latency = [];  // [p50, p99] ms per status

function row(cells, cls) {
  return `<tr${cls ? ` class="${cls}"` : ''}>` + cells.map((c) => `<td>${c}</td>`).join('') + '</tr>';
}
function esc(s) {
  return String(s).replace(/[&<>"]/g, (ch) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' }[ch]));
}

function drawHealth(st) {
  state.status = st;
  const rows = [];
  for (const [name, c] of Object.entries(st.cameras || {})) {
    const errors = (c.lost || 0) + (c.incomplete || 0) + (c.wrong_size || 0);
    const vw = views[state.hello.rig.cameras.findIndex((k) => k.name === name)];
    rows.push(`<tr class="cam${c.state !== 'streaming' || c.error ? ' bad' : ''}" data-camera="${esc(name)}">` +
        [esc(name), esc(c.state), c.fps.toFixed(1), c.frames, c.dropped,
         errors + (c.error ? ' ' + esc(c.error) : ''),
         vw ? vw.count : ''].map((x) => `<td>${x}</td>`).join('') + '</tr>');
  }
  $('cameras').tBodies[0].innerHTML = rows.join('');
  const p = st.pipeline || {};
  const lat = p.latency_us || {};
  $('pipeline').tBodies[0].innerHTML =
      row(['cameras streaming', `<span id="h-streaming">${st.cameras_streaming}</span>`]) +
      row(['frame sets a second', (p.fps || 0).toFixed(1)]) +
      row(['frame sets', `<span id="h-frames">${p.frames}</span>`]) +
      row(['incomplete sets', `<span id="h-incomplete">${p.incomplete_sets}</span>`],
          p.incomplete_sets ? 'bad' : '') +
      row(['dropped sets', `<span id="h-dropped">${p.dropped_sets}</span>`], p.dropped_sets ? 'bad' : '') +
      row(['late camera frames', p.late]) +
      row(['latency p50 / p99 / max', `${(lat.p50 / 1000).toFixed(2)} / ${(lat.p99 / 1000).toFixed(2)} / ` +
          `${(lat.max / 1000).toFixed(2)} ms`]);
  latency.push([lat.p50 / 1000, lat.p99 / 1000]);
  if (latency.length > 120) latency.shift();
  plotLatency();
  const r = st.recording;
  $('recording').innerHTML = r ? `recording into <b>${esc(r.dir)}</b>: ${r.frames} sets` +
      (r.dropped_sets ? `, ${r.dropped_sets} dropped` : '') + (r.error ? `, <b>${esc(r.error)}</b>` : '')
      : 'not recording';
}

function plotLatency() {
  const c = $('latency'), g = c.getContext('2d');
  g.fillStyle = '#101215';
  g.fillRect(0, 0, c.width, c.height);
  const top = Math.max(1, ...latency.map((l) => l[1])) * 1.2;
  g.fillStyle = '#789';
  g.font = '10px sans-serif';
  g.fillText(top.toFixed(1) + ' ms', 2, 10);
  [[0, '#6cf'], [1, '#fa5']].forEach(([k, color]) => {
    g.strokeStyle = color;
    g.beginPath();
    latency.forEach((l, i) => {
      const x = (i / 119) * c.width, y = c.height - (l[k] / top) * c.height;
      i ? g.lineTo(x, y) : g.moveTo(x, y);
    });
    g.stroke();
  });
}

function showQuality(hello) {
  const rows = [];
  for (const [k, v] of Object.entries(hello.rig.quality || {})) rows.push(row([esc(k), fmt(v)]));
  for (const c of hello.rig.cameras)
    for (const [k, v] of Object.entries(c.quality || {})) rows.push(row([esc(c.name + ' ' + k), fmt(v)]));
  $('quality').tBodies[0].innerHTML = rows.length ? rows.join('') : row(['no quality figures in the rig']);
}
function fmt(v) { return typeof v === 'number' ? (Math.abs(v) < 100 ? v.toPrecision(3) : v.toFixed(0)) : esc(v); }

// ---------------------------------------------------------------- connection
let pending = null, drawing = false, drawnAt = [];

function send(obj) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(obj)); }

function onFrame(m) {
  pending = m;
  if (drawing) return;
  drawing = true;
  requestAnimationFrame(() => {
    const m2 = pending;
    pending = null;
    drawing = false;
    const f = m2.frame;
    state.frame = f.frame;
    $('frame').textContent = f.frame;
    draw3d(f);
    drawViews(f, m2.views);
    state.framesDrawn++;
    const now = performance.now();
    drawnAt.push(now);
    while (drawnAt.length && now - drawnAt[0] > 1000) drawnAt.shift();
    $('fps').textContent = drawnAt.length;
    send({ cmd: 'next' });  // drawn: the next one
  });
}

function onMessage(e) {
  let m;
  try { m = JSON.parse(e.data); } catch (err) { state.errors.push('not JSON from the service'); return; }
  if (m.type === 'hello') {
    state.hello = m;
    setup3d(m);
    setupViews(m);
    showQuality(m);
    $('replay').hidden = !m.replay;
    state.paused = m.paused;
    $('pause').textContent = m.paused ? 'resume' : 'pause';
    if (m.paused) $('paused').textContent = 'paused';
    send({ cmd: 'next' });
  } else if (m.type === 'frame') {
    state.lastViews = m.views;
    onFrame(m);
  } else if (m.type === 'image') {
    onImage(m);
  } else if (m.type === 'status') {
    drawHealth(m.status);
  } else if (m.type === 'reply') {
    state.replies.push(m);
    onReply(m);
  } else if (m.type === 'error') {
    state.errors.push(m.error);
  }
}

function onImage(m) {
  const vw = views[m.camera];
  if (!vw || !vw.on) return;
  const img = new Image();
  img.onload = () => {
    if (!vw.on) return;
    vw.img = img;
    const prev = state.images[m.camera];
    state.images[m.camera] = { frame_id: m.frame_id, width: img.naturalWidth,
      height: img.naturalHeight, scale: m.scale, received: prev ? prev.received + 1 : 1,
      // The blobs of the newest frame when it came, for a look at where its bright spots are.
      blobs: state.lastViews && state.lastViews[m.camera] ? state.lastViews[m.camera].blobs : [] };
  };
  img.src = 'data:image/png;base64,' + m.png;
}

function onReply(m) {
  const r = m.reply;
  if (m.cmd === 'pause' || m.cmd === 'resume' || m.cmd === 'step') {
    if (r.ok) {
      state.paused = r.paused;
      $('pause').textContent = r.paused ? 'resume' : 'pause';
      $('paused').textContent = r.paused ? `paused at ${r.frame}` : '';
    } else {
      $('paused').textContent = r.error;
    }
  } else if (m.cmd === 'record-start' || m.cmd === 'record-stop') {
    $('record-msg').textContent = r.ok ? (m.cmd === 'record-start' ? `recording ${r.dir}` :
        `stopped: ${r.frames} sets in ${r.dir}`) : r.error;
  }
}

function connect() {
  let opened = false;
  ws = new WebSocket(`ws://${location.host}/ws` + (token ? `?token=${encodeURIComponent(token)}` : ''));
  ws.onopen = () => {
    opened = true;
    state.connected = true;
    state.refused = false;
    $('conn').textContent = 'connected';
    if (token) sessionStorage.setItem('yubi-token', token);
  };
  ws.onmessage = onMessage;
  ws.onclose = () => {
    state.connected = false;
    if (!opened) {
      state.refused = true;
      $('conn').textContent = 'refused: a wrong access token, or too many viewers';
      sessionStorage.removeItem('yubi-token');
      const t = window.prompt('yubi viewer: the access token yubi serve printed');
      if (t) {
        token = t.trim();
        setTimeout(connect, 100);
      }
      return;
    }
    $('conn').textContent = 'disconnected: reconnecting…';
    setTimeout(() => location.reload(), 1500);
  };
}

$('pause').onclick = () => send({ cmd: state.paused ? 'resume' : 'pause' });
$('step').onclick = () => send({ cmd: 'step' });
$('record-start').onclick = () => {
  const dir = $('record-dir').value.trim();
  if (dir) send({ cmd: 'record-start', dir });
  else $('record-msg').textContent = 'give the folder to record into';
};
$('record-stop').onclick = () => send({ cmd: 'record-stop' });
connect();
