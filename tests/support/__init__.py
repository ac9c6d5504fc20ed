"""Helpers the tests share: problems built once, the spec's rules restated, the CLI, the JSON schemas.

Import each from its module (tests.support.problems, .independent, .cli, .schemas): the package itself
imports nothing, so a test that needs only the CLI helper never loads the planner's tables.
"""
