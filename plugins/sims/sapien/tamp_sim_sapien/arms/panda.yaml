# Franka Emika Panda (example-robot-data's panda_description). Its own Franka Hand, everything
# below panda_link8, is replaced by the problem's hand (docs/motion.md: why).
name: panda
urdf: package://example-robot-data/robots/panda_description/urdf/panda.urdf
srdf: package://example-robot-data/robots/panda_description/srdf/panda.srdf
base_link: panda_link0
flange_link: panda_link8     # z points out of the flange
flange_rpy: [0.0, 0.0, 0.7853981633974483]   # closing along the Franka Hand's finger axis
# the Franka "ready" pose: elbow up, tool down above the table's near half
home: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
# The Panda stands 15 cm below the table top: level with it, the arm cannot come down top-down
# with a 20 cm gripper within ~25 cm of its base, where Chess has its goal rank.
table_height: 0.15
