# Retargeting correspondence of the built-in hand 'parallel_jaw' (read by retargeting/hand_files.py).
# Panda hand: only the thumb-index tip distance is used (mode pinch); the two finger pads are
# asked to be that far apart, symmetrically about their centre.
# keypoint: human keypoint, MANO order (retargeting/keypoints.py: 0 wrist, 1-4 thumb CMC..tip,
#   5-8 index MCP..tip, 9-12 middle, 13-16 ring, 17-20 little); frame: robot body or site (name
#   without its namespace prefix is enough); weight: its weight in the IK cost (>= 0); role: wrist,
#   base, knuckle, middle, distal or tip (tips are the fingertip residuals reported).
format_version: 1
hand: parallel_jaw
mode: pinch
palm_site: palm
links:
  - {keypoint: 4, frame: left_tip, weight: 1.0, role: tip}
  - {keypoint: 8, frame: right_tip, weight: 1.0, role: tip}
chains: []
