# Marker set written by yubi; lengths are marker-to-marker distances in mm.
format: yubi.markerset/1
name: "two_finger"
marker_diameter_mm: 5
scale_range: [0.97, 1.03]
subject: {name: "demo-default", frames: 14390, scale: 1.0007}
markers:
  - {label: "J1", name: "index tip"}
  - {label: "J2", name: "index DIP"}
  - {label: "J3", name: "index PIP"}
  - {label: "J4", name: "index MP"}
  - {label: "J5", name: "thumb CM"}
  - {label: "J6", name: "wrist"}
  - {label: "J7", name: "thumb MP"}
  - {label: "J8", name: "thumb IP"}
  - {label: "J9", name: "thumb tip"}
chains:
  - {name: "index", labels: ["J1", "J2", "J3", "J4", "J6"]}
  - {name: "thumb", labels: ["J9", "J8", "J7", "J5", "J6"]}
segments:
  - {from: "J1", to: "J2", nominal_mm: 21.71, min_mm: 17.01, max_mm: 26.52, sd_mm: 1.6}
  - {from: "J2", to: "J3", nominal_mm: 30.62, min_mm: 21.01, max_mm: 39.33, sd_mm: 4.2}
  - {from: "J3", to: "J4", nominal_mm: 48.89, min_mm: 35.72, max_mm: 60.44, sd_mm: 4.3}
  - {from: "J4", to: "J6", nominal_mm: 72.33, min_mm: 63.94, max_mm: 80.15, sd_mm: 3.5}
  - {from: "J9", to: "J8", nominal_mm: 27.06, min_mm: 20.61, max_mm: 33.12, sd_mm: 2.5}
  - {from: "J8", to: "J7", nominal_mm: 37.25, min_mm: 27.62, max_mm: 46.43, sd_mm: 3.1}
  - {from: "J7", to: "J5", nominal_mm: 50.83, min_mm: 39.83, max_mm: 60.84, sd_mm: 3}
  - {from: "J5", to: "J6", nominal_mm: 37.41, min_mm: 30.72, max_mm: 45.03, sd_mm: 2.5}
  - {from: "J4", to: "J5", nominal_mm: 54.23, min_mm: 43.23, max_mm: 64.74, sd_mm: 3.2}
angles:
  - {at: "J2", between: ["J1", "J3"], min_deg: 104, max_deg: 180}
  - {at: "J3", between: ["J2", "J4"], min_deg: 74, max_deg: 180}
  - {at: "J4", between: ["J3", "J6"], min_deg: 85, max_deg: 180}
  - {at: "J4", between: ["J3", "J5"], min_deg: 70, max_deg: 180}
  - {at: "J6", between: ["J4", "J5"], min_deg: 30, max_deg: 62}
  - {at: "J5", between: ["J6", "J7"], min_deg: 115, max_deg: 180}
  - {at: "J5", between: ["J4", "J7"], min_deg: 25, max_deg: 126}
  - {at: "J7", between: ["J5", "J8"], min_deg: 106, max_deg: 180}
  - {at: "J8", between: ["J7", "J9"], min_deg: 96, max_deg: 180}
