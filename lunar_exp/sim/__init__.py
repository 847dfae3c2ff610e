"""Composer entities: the robot and the lunar terrain arena."""
