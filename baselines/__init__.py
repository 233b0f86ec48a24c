"""Transition selectors and PPO training for GaitTransition-v1."""
