# An adult hand (mm): bone lengths between joint centres. Marker diameter 5 mm, as in the paper.
name: default
index_metacarpal: 68.0
index_proximal: 40.0
index_middle: 23.0
index_distal: 19.0
thumb_cm_offset: [22.0, -8.0, -20.0]
thumb_metacarpal: 45.0
thumb_proximal: 31.0
thumb_distal: 24.0
finger_thickness_scale: 1.0
marker_diameter: 5.0
