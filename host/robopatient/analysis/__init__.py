"""Figures and statistics from session logs (`robopatient analyze`).

loading   adapters from files onto one data model (Session, Trial)
measures  per-trial numbers from force traces (maximum, trigger time, resting level)
stats     pure statistical functions (rates, Fisher, chi-square, rank tests), each test named
          with its assumptions
quality   data-quality warnings
summary   the whole analysis of a set of sessions, as plain tables
figures   matplotlib figures (Agg, no display)
report    the report: HTML + PNG + CSV
cli_analyze  the command (and its --json summary)
"""
