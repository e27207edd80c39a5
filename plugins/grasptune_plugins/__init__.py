"""GraspTune's built-in plugins. Each module registers its components through the same
``grasptune`` entry points a third-party plugin uses (see pyproject.toml)."""
