"""The independent checker: replays programs and cells with its own scene reader, FK and distance check.

It shares only the file formats (`app.programs.format`, the JSON Schemas) and `app.io` with the planner.
"""
