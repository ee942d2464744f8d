# The paper's two-finger marker set: nine 5 mm markers on the thumb and index finger.
# Segment lengths are marker-to-marker distances (mm) for an adult hand (configs/subjects/default.yaml):
# `nominal_mm` is the median over the range of motion (every joint anywhere within its limits),
# `sd_mm` its standard deviation there, and [min_mm, max_mm] the range it takes (markers over a joint
# move apart as it flexes), widened by 2 mm. J4-J5 is not on a chain: it is a link across the palm,
# which bends little, and it makes the two chains hard to confuse. `angles`: the angle between two
# segments meeting at a marker (180 = straight) over the range of motion, widened by 10 degrees: the
# shape that keeps a finger from being labelled bent backwards. `scale_range`: a person's hand may
# be up to 15 % smaller or larger overall; `yubi calibrate subject` learns one person's values.
format: yubi.markerset/1
name: two_finger
marker_diameter_mm: 5
scale_range: [0.85, 1.15]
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
  - {from: J1, to: J2, nominal_mm: 21.9, min_mm: 17.0, max_mm: 26.5, sd_mm: 1.6}
  - {from: J2, to: J3, nominal_mm: 30.7, min_mm: 21.0, max_mm: 39.3, sd_mm: 4.2}
  - {from: J3, to: J4, nominal_mm: 48.8, min_mm: 35.7, max_mm: 60.4, sd_mm: 4.3}
  - {from: J4, to: J6, nominal_mm: 72.2, min_mm: 63.9, max_mm: 80.1, sd_mm: 3.5}
  - {from: J9, to: J8, nominal_mm: 27.1, min_mm: 20.6, max_mm: 33.1, sd_mm: 2.5}
  - {from: J8, to: J7, nominal_mm: 37.3, min_mm: 27.6, max_mm: 46.4, sd_mm: 3.1}
  - {from: J7, to: J5, nominal_mm: 50.9, min_mm: 39.8, max_mm: 60.8, sd_mm: 3.0}
  - {from: J5, to: J6, nominal_mm: 37.3, min_mm: 30.7, max_mm: 45.0, sd_mm: 2.5}
  - {from: J4, to: J5, nominal_mm: 54.1, min_mm: 43.2, max_mm: 64.7, sd_mm: 3.2}
angles:
  - {at: J2, between: [J1, J3], min_deg: 104, max_deg: 180}
  - {at: J3, between: [J2, J4], min_deg: 74, max_deg: 180}
  - {at: J4, between: [J3, J6], min_deg: 85, max_deg: 180}
  - {at: J4, between: [J3, J5], min_deg: 70, max_deg: 180}
  - {at: J6, between: [J4, J5], min_deg: 30, max_deg: 62}
  - {at: J5, between: [J6, J7], min_deg: 115, max_deg: 180}
  - {at: J5, between: [J4, J7], min_deg: 25, max_deg: 126}
  - {at: J7, between: [J5, J8], min_deg: 106, max_deg: 180}
  - {at: J8, between: [J7, J9], min_deg: 96, max_deg: 180}
