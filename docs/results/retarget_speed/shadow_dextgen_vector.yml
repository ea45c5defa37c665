# dex-retargeting vector-mode config for the project's ShadowHand (gymnasium-robotics' MJCF, as the
# retargeter sees it), made from dex-retargeting 0.5.0's configs/teleop/shadow_hand_right.yml:
# the same ten human keypoint pairs (wrist -> the five tips and wrist -> the five "middle" keypoints
# 2, 6, 10, 14, 18, MediaPipe / MANO order), its low-pass filter, its optimiser defaults; the links are
# our model's (shadow_urdf.py writes the URDF; compare.py points urdf_path at it).
# Changed from the shipped file, and why:
#   origin link  palm -> robot0:wrist     our keypoint 0 (wrist) is the robot0:wrist frame (the WRJ1 axis);
#                                         robot0:palm is 34 mm further, on the WRJ0 axis
#   task links   thtip.. -> robot0:S_*tip the fingertip sites (the tips our retargeter fits and reports)
#                thmiddle -> robot0:thmiddle (same point as robot0:thhub, where our keypoint 2 lies),
#                ffmiddle.. -> robot0:ffmiddle.. (our keypoints 6, 10, 14, 18)
#   scaling_factor 1.2 -> 1.0             the motion's keypoints are already ShadowHand-sized
#                                         (retargeting/motion.py: our hand's own frames)
#   target_joint_names                    required by dex-retargeting with mimic joints: the 20
#                                         independent joints (our z), the four J0 mimic their J1
retargeting:
  type: vector
  urdf_path: shadow_dextgen.urdf

  target_joint_names: [ "robot0:WRJ1", "robot0:WRJ0",
                        "robot0:FFJ3", "robot0:FFJ2", "robot0:FFJ1",
                        "robot0:MFJ3", "robot0:MFJ2", "robot0:MFJ1",
                        "robot0:RFJ3", "robot0:RFJ2", "robot0:RFJ1",
                        "robot0:LFJ4", "robot0:LFJ3", "robot0:LFJ2", "robot0:LFJ1",
                        "robot0:THJ4", "robot0:THJ3", "robot0:THJ2", "robot0:THJ1", "robot0:THJ0" ]

  target_origin_link_names: [ "robot0:wrist", "robot0:wrist", "robot0:wrist", "robot0:wrist", "robot0:wrist",
                              "robot0:wrist", "robot0:wrist", "robot0:wrist", "robot0:wrist", "robot0:wrist" ]
  target_task_link_names: [ "robot0:S_thtip", "robot0:S_fftip", "robot0:S_mftip", "robot0:S_rftip", "robot0:S_lftip",
                            "robot0:thmiddle", "robot0:ffmiddle", "robot0:mfmiddle", "robot0:rfmiddle", "robot0:lfmiddle" ]
  scaling_factor: 1.0

  target_link_human_indices: [ [ 0, 0, 0, 0, 0, 0, 0, 0, 0, 0 ], [ 4, 8, 12, 16, 20, 2, 6, 10, 14, 18 ] ]

  # as the shipped teleop config: a smaller alpha means stronger filtering
  low_pass_alpha: 0.2
