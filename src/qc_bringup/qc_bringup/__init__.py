"""Scenario runner, recordings and reports for the quarter-car SIL."""
