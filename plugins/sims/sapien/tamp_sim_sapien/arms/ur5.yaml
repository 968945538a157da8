# Universal Robots UR5 (example-robot-data's ur_description), the default arm.
name: ur5
urdf: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
srdf: package://example-robot-data/robots/ur_description/srdf/ur5.srdf
base_link: base_link
flange_link: ee_link         # x points out of the flange
flange_rpy: [1.5707963267948966, 0.0, 1.5707963267948966]   # z = x_ee, closing along y_ee
# elbow up, tool down above the table's near half
home: [0.0, -1.9, 1.9, -1.571, -1.571, 0.0]
ik_seeds:
  - [0.0, -1.9, 1.9, -1.571, 1.571, 0.0]   # the other wrist
