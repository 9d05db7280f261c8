"""Benchmarks: each module `NAME` here is `python -m gmrl_lite bench NAME`.

Benchmarks print figures measured in one process and end with one
`key=value` line; they are commands, never timed tests.
"""
