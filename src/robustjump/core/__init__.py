"""The robot-agnostic core: systems, sets, synthesis, integration, certification, validation."""
