"""Graph runner, embedded runner, MCAP recorder, monitor and reports for the tendon-driven finger."""
