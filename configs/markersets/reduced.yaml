# The reduced marker set: the two fingertips and the back of the hand only (J1, J9; J4, J5, J6),
# five 5 mm markers. The finger joints J2, J3, J7, J8 are not worn: the subject's model gives them
# every frame, from its fallback (fitted by `yubi calibrate subject` to a capture of the full set),
# whose inputs are the fingertips' positions and their directions from the hand (J4→J1, J5→J9),
# since without J2 and J8 there is no distal direction.
# A segment from a fingertip to its chain's base spans the whole finger, so its length varies with
# the finger's flexion: the ranges are those of the simulated default hand's free motion (160 s),
# widened by 3 mm (and by 10 degrees for the angles); nominal_mm is the median there, sd_mm half the
# spread of its middle 68 %.
format: yubi.markerset/1
name: reduced
marker_diameter_mm: 5
scale_range: [0.85, 1.15]
# A fingertip is the last marker of its finger: a point with points on two opposite sides within
# 45 mm (the finger joints' markers, where a full set is worn or seen) is not given its label while
# anything else fits.
end_clearance_mm: 45
markers:
  - {label: J1, name: index tip}
  - {label: J4, name: index MP}
  - {label: J5, name: thumb CM}
  - {label: J6, name: wrist}
  - {label: J9, name: thumb tip}
chains:
  - {name: index, labels: [J1, J4, J6]}
  - {name: thumb, labels: [J9, J5, J6]}
segments:
  - {from: J1, to: J4, nominal_mm: 85.4, min_mm: 54.3, max_mm: 96.5, sd_mm: 6.7}
  - {from: J4, to: J6, nominal_mm: 72.3, min_mm: 63.2, max_mm: 80.9, sd_mm: 2.2}
  - {from: J9, to: J5, nominal_mm: 103.7, min_mm: 88.8, max_mm: 110.9, sd_mm: 2.7}
  - {from: J5, to: J6, nominal_mm: 37.4, min_mm: 30.4, max_mm: 44.9, sd_mm: 1.5}
  - {from: J4, to: J5, nominal_mm: 54.3, min_mm: 44.9, max_mm: 62.9, sd_mm: 2.0}
  # Links from each fingertip to the wrist: with only one segment each along its chain, a
  # fingertip is otherwise free to take the other's place (a swap) or a reflection's.
  - {from: J1, to: J6, nominal_mm: 131.6, min_mm: 71.5, max_mm: 157.1, sd_mm: 16.7}
  - {from: J9, to: J6, nominal_mm: 134.3, min_mm: 111.6, max_mm: 144.6, sd_mm: 4.4}
angles:
  - {at: J4, between: [J1, J6], min_deg: 44, max_deg: 175}
  - {at: J5, between: [J9, J6], min_deg: 97, max_deg: 180}
  - {at: J6, between: [J4, J5], min_deg: 34, max_deg: 60}
