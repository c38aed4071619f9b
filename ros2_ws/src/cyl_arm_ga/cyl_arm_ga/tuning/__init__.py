"""A tuning run of either objective: its settings, its problems, the Run that drives a search
generation by generation, the run directory and what a run says."""
