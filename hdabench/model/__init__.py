"""What flows: Scene, SceneInput, Detection, lander profiles, CRS and bodies."""
