"""The running line: a feed seen by a camera, one to four robots, policies, interlocks and the line report.

It builds on planning (one decision problem per robot) and the program compiler.
"""
