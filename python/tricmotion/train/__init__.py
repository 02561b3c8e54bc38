"""Training: the TriC-Motion objective (losses), the loop (1 process or DDP), checkpoints, the CLI."""
