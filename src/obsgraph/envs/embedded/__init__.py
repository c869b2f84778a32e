"""The embedded world: procedural houses, renderers and a kinematic environment."""
