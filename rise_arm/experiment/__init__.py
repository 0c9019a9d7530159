"""The experiment layer: configurations resolved into scenarios, runs, metrics and reports."""
