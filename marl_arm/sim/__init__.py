"""The pybullet layer: the arm, the tray, the objects, the camera and the automatic grasp.

It knows pybullet and nothing of agents or learning.
"""
