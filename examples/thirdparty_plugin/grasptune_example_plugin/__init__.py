"""An example GraspTune plugin package."""
