"""Trajectory evaluation: association, alignment and error metrics (pure functions), plus the
plots and reports around them. Metric modules do no I/O and no plotting; docs/evaluation.md
states every convention (they follow evo's, so numbers compare with published tables)."""
