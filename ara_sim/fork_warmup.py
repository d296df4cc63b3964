"""Imported by the batch's fork server before it forks any trial's process (`ara_sim.batch`).

Work every trial repeats and none changes is done here once, so each forked worker starts
with it: the robot's share of a world's XML written (`scenes.world.robot_xml`; each twin adds
only its scene's), the home keyframe read, and the controllers' kinematic arm compiled
(`controllers.kinematics`; each trial gets its own copy). Nothing here opens a GL context or
starts a thread: the server must fork cleanly.
"""

from ara_sim.twin import home_joint_positions
from controllers.kinematics import home_arm, kinematic_model
from scenes.world import robot_xml

robot_xml()
home_joint_positions()
kinematic_model()
home_arm()
