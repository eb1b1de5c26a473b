# Our 21-DoF humanoid (robots/humanoid21): names the task reads from the MJCF.
scene: robots/humanoid21/scene.xml
base_body: pelvis
racket_pos: racket_pos
racket_quat: racket_quat
racket_linvel: racket_linvel
feet_pos: [left_foot_pos, right_foot_pos]
feet_quat: [left_foot_quat, right_foot_quat]
feet_linvel: [left_foot_linvel, right_foot_linvel]
feet_contact: [left_foot_contact, right_foot_contact]
collision: collision_contact
com_linvel: com_linvel
contact_threshold: 1.0   # N
# the `hold` reward's ready pose: arm joint -> angle (rad); joints not named (and null) are home.
# This one raises the racket arm to the mean hitting pose of tools/reach_study.py (the targets
# are above the head, home holds the arm low; TRAINING.md "S2, run 3"). Change a joint:
# robot.hold_pose.right_elbow_pitch=1.0; add one: +robot.hold_pose.left_elbow_pitch=0.5;
# home for all (runs 1-2): robot.hold_pose=null.
hold_pose: {right_shoulder_pitch: -1.68, right_shoulder_roll: 0.34, right_shoulder_yaw: 0.19, right_elbow_pitch: 1.33}
