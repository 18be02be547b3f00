"""What the skill-combination baselines (the hierarchical and the VAE kind) share: the high-level config and its
training over a frozen low level."""
