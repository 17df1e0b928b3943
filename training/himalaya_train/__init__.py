"""Himalaya's denoiser training toolkit (see docs/training.md). Needs only torch and numpy."""
