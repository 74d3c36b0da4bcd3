"""Perception: DINOv2 attention featurisation for the voxel observation."""
