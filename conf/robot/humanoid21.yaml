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
hold_pose: null          # arm joint -> angle (rad) for the `hold` reward, e.g. robot.hold_pose={right_elbow_pitch:1.3}; null = the home pose
