"""Validation: plots now; closed-loop simulation and reports in later releases."""
