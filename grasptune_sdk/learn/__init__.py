"""GraspTune package."""
