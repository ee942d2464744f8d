# Marker set written by yubi; lengths are marker-to-marker distances in mm.
format: yubi.markerset/1
name: "two_finger"
marker_diameter_mm: 5
scale_range: [0.97, 1.03]
subject: {name: "demo-default", frames: 4790, scale: 1.0024}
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
  - {from: "J1", to: "J2", nominal_mm: 21.68, min_mm: 17.04, max_mm: 26.56, sd_mm: 1.6}
  - {from: "J2", to: "J3", nominal_mm: 30.61, min_mm: 21.05, max_mm: 39.4, sd_mm: 4.21}
  - {from: "J3", to: "J4", nominal_mm: 49.12, min_mm: 35.79, max_mm: 60.55, sd_mm: 4.31}
  - {from: "J4", to: "J6", nominal_mm: 72.57, min_mm: 64.05, max_mm: 80.29, sd_mm: 3.51}
  - {from: "J9", to: "J8", nominal_mm: 27.23, min_mm: 20.65, max_mm: 33.18, sd_mm: 2.51}
  - {from: "J8", to: "J7", nominal_mm: 37.39, min_mm: 27.67, max_mm: 46.51, sd_mm: 3.11}
  - {from: "J7", to: "J5", nominal_mm: 50.71, min_mm: 39.9, max_mm: 60.95, sd_mm: 3.01}
  - {from: "J5", to: "J6", nominal_mm: 37.3, min_mm: 30.77, max_mm: 45.11, sd_mm: 2.51}
  - {from: "J4", to: "J5", nominal_mm: 54.3, min_mm: 43.3, max_mm: 64.86, sd_mm: 3.21}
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
