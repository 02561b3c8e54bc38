"""Text-motion evaluators (TMR-style contrastive retrieval) and the T2M metrics on their embeddings.

`eval` scores every metric; `percep` gives the frozen motion encoder of the denoiser's L_p
(`load_motion_encoder`). They differ in seed and motion-encoder architecture, never share weights.
"""
from tricmotion.evaluator.model import load_model, load_motion_encoder  # noqa: E402,F401
