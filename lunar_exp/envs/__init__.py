"""Steppers that feed the landing MDP, wrapped as TorchRL environments."""
