# The paper's two-finger marker set: nine 5 mm markers on the thumb and index finger.
# Segment lengths are marker-to-marker distances (mm) for an adult hand: `nominal_mm` with the
# fingers nearly straight, and the range [min_mm, max_mm] they take over the whole range of motion
# (markers over a joint move apart as it flexes), widened by 2 mm. `yubi calibrate subject` learns
# one person's values.
format: yubi.markerset/1
name: two_finger
marker_diameter_mm: 5
markers:
  - {label: J1, name: index tip}
  - {label: J2, name: index DIP}
  - {label: J3, name: index PIP}
  - {label: J4, name: index MP}
  - {label: J5, name: thumb CM}
  - {label: J6, name: wrist}
  - {label: J7, name: thumb MP}
  - {label: J8, name: thumb IP}
  - {label: J9, name: thumb tip}
chains:
  - {name: index, labels: [J1, J2, J3, J4, J6]}
  - {name: thumb, labels: [J9, J8, J7, J5, J6]}
segments:
  - {from: J1, to: J2, nominal_mm: 19.9, min_mm: 17.2, max_mm: 26.2}
  - {from: J2, to: J3, nominal_mm: 25.4, min_mm: 21.6, max_mm: 38.5}
  - {from: J3, to: J4, nominal_mm: 42.7, min_mm: 39.3, max_mm: 56.8}
  - {from: J4, to: J6, nominal_mm: 69.4, min_mm: 66.1, max_mm: 79.3}
  - {from: J9, to: J8, nominal_mm: 25.0, min_mm: 20.6, max_mm: 32.8}
  - {from: J8, to: J7, nominal_mm: 33.6, min_mm: 30.1, max_mm: 43.6}
  - {from: J7, to: J5, nominal_mm: 48.5, min_mm: 42.9, max_mm: 58.0}
  - {from: J5, to: J6, nominal_mm: 36.6, min_mm: 31.4, max_mm: 42.8}
