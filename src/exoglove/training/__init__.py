"""Training: PPO runs (behaviour prior, manipulation, glove) as resumable run folders, and their policies."""
