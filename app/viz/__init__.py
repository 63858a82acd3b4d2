"""Pictures of a run drawn without a viewer (OpenCV): the run plot, map layers."""
