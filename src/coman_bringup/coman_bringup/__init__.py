"""Bringup of the COMAN graph: the coman command, launch files, scenarios, reports."""
