# Retargeting correspondence of the built-in hand 'shadow' (read by retargeting/hand_files.py).
# ShadowHand (gymnasium-robotics' model, see robots/README.md): every human keypoint on the body or site of the same joint; fingertips on the S_*tip sites.
# keypoint: human keypoint, MANO order (retargeting/keypoints.py: 0 wrist, 1-4 thumb CMC..tip,
#   5-8 index MCP..tip, 9-12 middle, 13-16 ring, 17-20 little); frame: robot body or site (name
#   without its namespace prefix is enough); weight: its weight in the IK cost (>= 0); role: wrist,
#   base, knuckle, middle, distal or tip (tips are the fingertip residuals reported).
format_version: 1
hand: shadow
mode: chain
palm_site: palm
links:
  - {keypoint: 0, frame: wrist, weight: 0.1, role: wrist}
  - {keypoint: 1, frame: thbase, weight: 0.3, role: base}
  - {keypoint: 2, frame: thhub, weight: 0.5, role: middle}
  - {keypoint: 3, frame: thdistal, weight: 0.7, role: distal}
  - {keypoint: 4, frame: S_thtip, weight: 1.0, role: tip}
  - {keypoint: 5, frame: ffknuckle, weight: 0.3, role: knuckle}
  - {keypoint: 6, frame: ffmiddle, weight: 0.5, role: middle}
  - {keypoint: 7, frame: ffdistal, weight: 0.7, role: distal}
  - {keypoint: 8, frame: S_fftip, weight: 1.0, role: tip}
  - {keypoint: 9, frame: mfknuckle, weight: 0.3, role: knuckle}
  - {keypoint: 10, frame: mfmiddle, weight: 0.5, role: middle}
  - {keypoint: 11, frame: mfdistal, weight: 0.7, role: distal}
  - {keypoint: 12, frame: S_mftip, weight: 1.0, role: tip}
  - {keypoint: 13, frame: rfknuckle, weight: 0.3, role: knuckle}
  - {keypoint: 14, frame: rfmiddle, weight: 0.5, role: middle}
  - {keypoint: 15, frame: rfdistal, weight: 0.7, role: distal}
  - {keypoint: 16, frame: S_rftip, weight: 1.0, role: tip}
  - {keypoint: 17, frame: lfknuckle, weight: 0.3, role: knuckle}
  - {keypoint: 18, frame: lfmiddle, weight: 0.5, role: middle}
  - {keypoint: 19, frame: lfdistal, weight: 0.7, role: distal}
  - {keypoint: 20, frame: S_lftip, weight: 1.0, role: tip}
chains:  # bone-length scaling: the first keypoint at its robot frame, then the human bone directions
  - [1, 2, 3, 4]
  - [5, 6, 7, 8]
  - [9, 10, 11, 12]
  - [13, 14, 15, 16]
  - [17, 18, 19, 20]
