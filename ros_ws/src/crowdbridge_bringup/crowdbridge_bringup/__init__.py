"""crowdbridge bringup: the command, the recorder, scenarios and analysis."""
