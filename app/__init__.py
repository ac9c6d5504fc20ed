"""SortCell: plan and simulate a 4-DoF arm sorting cubes off a moving conveyor."""

__version__ = "0.1.0"
