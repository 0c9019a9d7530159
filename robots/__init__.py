"""Robot models shipped with rise_arm, installed as ``rise_arm.robots``; see README.md."""
