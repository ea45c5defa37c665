# Retargeting correspondence of the built-in hand 'barrett' (read by retargeting/hand_files.py).
# BarrettHand (robots/barrett/barrett.xml): finger 3 (fixed, opposite) is the thumb; fingers 1 and 2 spread
# mirror-symmetrically, f1 towards the radial side of its rest frame, f2 towards the ulnar side, so they
# stand for the index and the little finger. Knuckle site = flexion axis (MCP), prox site = distal joint
# (PIP; thumb: MCP), tip site = fingertip.
# keypoint: human keypoint, MANO order (retargeting/keypoints.py: 0 wrist, 1-4 thumb CMC..tip,
#   5-8 index MCP..tip, 9-12 middle, 13-16 ring, 17-20 little); frame: robot body or site (name
#   without its namespace prefix is enough); weight: its weight in the IK cost (>= 0); role: wrist,
#   base, knuckle, middle, distal or tip (tips are the fingertip residuals reported).
format_version: 1
hand: barrett
mode: chain
palm_site: palm
links:
  - {keypoint: 1, frame: f3_knuckle, weight: 0.3, role: knuckle}
  - {keypoint: 2, frame: f3_prox, weight: 0.5, role: middle}
  - {keypoint: 4, frame: f3_tip, weight: 1.0, role: tip}
  - {keypoint: 5, frame: f1_knuckle, weight: 0.3, role: knuckle}
  - {keypoint: 6, frame: f1_prox, weight: 0.5, role: middle}
  - {keypoint: 8, frame: f1_tip, weight: 1.0, role: tip}
  - {keypoint: 17, frame: f2_knuckle, weight: 0.3, role: knuckle}
  - {keypoint: 18, frame: f2_prox, weight: 0.5, role: middle}
  - {keypoint: 20, frame: f2_tip, weight: 1.0, role: tip}
chains:  # bone-length scaling: the first keypoint at its robot frame, then the human bone directions
  - [1, 2, 4]
  - [5, 6, 8]
  - [17, 18, 20]
