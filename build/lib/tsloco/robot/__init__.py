"""Cassie: the model and what the robot knows about itself.

:mod:`~tsloco.robot.model` builds Menagerie's ``agility_cassie`` with the simulator
variants (floor / hung / held) through ``MjSpec``; :mod:`~tsloco.robot.state` holds the
index tables (motors, passive joints, feet, sensors), the state estimator's read-out,
the measured GRF and the task-space frames.
"""
