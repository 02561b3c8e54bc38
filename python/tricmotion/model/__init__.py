"""The TriC-Motion denoiser. See denoiser.py for the interface and block.py for one block."""
from .config import DOMAINS, ModelConfig
from .denoiser import TriCMotion, TriCMotionInference, count_parameters

__all__ = ["DOMAINS", "ModelConfig", "TriCMotion", "TriCMotionInference", "count_parameters"]
