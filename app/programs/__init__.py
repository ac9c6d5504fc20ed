"""What leaves the tool: the robot program's file format and the compiler from a schedule to a program.

The format (`app.programs.format`) is what the verifier shares with the planner, and nothing else.
"""
