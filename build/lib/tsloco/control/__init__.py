"""Controllers: task-space inverse dynamics (paper) and the joint-space PD baseline."""
