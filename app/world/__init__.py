"""What exists: robots, their kinematics and motion, the belt and its scene, the feed of cubes.

Everything above builds on this room; it imports nothing of planning, the line or the front ends.
"""
