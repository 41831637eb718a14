"""The throwing arm: a planar two-link arm that releases a ball into a basket."""
