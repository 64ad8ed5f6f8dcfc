"""tsloco: learning bipedal locomotion with task-space actions (Duan et al., ICRA 2021)."""

__version__ = "0.1.0"
