# A smaller adult hand (mm), for testing that subject calibration and labelling adapt.
name: small
index_metacarpal: 61.0
index_proximal: 35.5
index_middle: 20.5
index_distal: 17.0
thumb_cm_offset: [20.0, -7.0, -18.0]
thumb_metacarpal: 40.0
thumb_proximal: 27.5
thumb_distal: 21.5
finger_thickness_scale: 0.9
marker_diameter: 5.0
