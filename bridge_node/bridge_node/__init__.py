"""The bridge: deck dynamics, the lockstep barrier and the /bridge node."""
