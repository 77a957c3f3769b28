//! RRT* planning for the needle and gripper arms (see README.md; built in a later issue).
