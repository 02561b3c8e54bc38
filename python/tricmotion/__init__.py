"""TriC-Motion Web: tri-domain causal text-to-motion diffusion, trained on open mocap, run in a browser."""
__version__ = "0.1.0"
