format: yubi.markerset/1
name: "reduced"
marker_diameter_mm: 5
scale_range: [0.85, 1.15]
end_clearance_mm: 45
subject: {name: "demo-default", frames: 28766, scale: 0.9868}
markers:
  - {label: "J1", name: "index tip"}
  - {label: "J4", name: "index MP"}
  - {label: "J5", name: "thumb CM"}
  - {label: "J6", name: "wrist"}
  - {label: "J9", name: "thumb tip"}
chains:
  - {name: "index", labels: ["J1", "J4", "J6"]}
  - {name: "thumb", labels: ["J9", "J5", "J6"]}
segments:
  - {from: "J1", to: "J4", nominal_mm: 85.4, min_mm: 54.3, max_mm: 96.5, sd_mm: 6.7}
  - {from: "J4", to: "J6", nominal_mm: 72.3, min_mm: 63.2, max_mm: 80.9, sd_mm: 2.2}
  - {from: "J9", to: "J5", nominal_mm: 103.7, min_mm: 88.8, max_mm: 110.9, sd_mm: 2.7}
  - {from: "J5", to: "J6", nominal_mm: 37.4, min_mm: 30.4, max_mm: 44.9, sd_mm: 1.5}
  - {from: "J4", to: "J5", nominal_mm: 54.3, min_mm: 44.9, max_mm: 62.9, sd_mm: 2}
  - {from: "J1", to: "J6", nominal_mm: 131.6, min_mm: 71.5, max_mm: 157.1, sd_mm: 16.7}
  - {from: "J9", to: "J6", nominal_mm: 134.3, min_mm: 111.6, max_mm: 144.6, sd_mm: 4.4}
angles:
  - {at: "J4", between: ["J1", "J6"], min_deg: 44, max_deg: 175}
  - {at: "J5", between: ["J9", "J6"], min_deg: 97, max_deg: 180}
  - {at: "J6", between: ["J4", "J5"], min_deg: 34, max_deg: 60}
workspaces:
  - label: "J1"
    frame: ["J4", "J5", "J6"]
    radius_mm: 8
    points:
      - [-14.6, -49.1, -73]
      - [-15.1, -49.2, -72.9]
      - [-18.2, -50, -72.2]
  - label: "J9"
    frame: ["J4", "J5", "J6"]
    radius_mm: 8
    points:
      - [48.4, -92.3, -53.2]
      - [50.3, -93.1, -52.3]
      - [51.1, -93.4, -51.9]
