"""The climbing robot: a bar that swings on one peg, lets go, flies and catches another."""
