"""The rare-action issue's own prompts on the CLI's path, with and without retrieval (docs/retrieval.md).

    python scripts/experiments/issue_prompts.py

Each prompt as `tricmotion sample PROMPT --seconds 6 --seed S` makes it, and at the length the action
checks use (the label's median GT length: the checks' distances and speeds are calibrated there;
at least 2 s) (pipeline.generate on the
shipped bundle, DPM-10, guidance 2, planted feet), seeds 0-2, judged by the action check of the label
the prompt means (evaluator/action_checks.json), plus the wrist's reach in front of the neck for the
punches. Prints passes per prompt and setting.
"""
import numpy as np

PROMPTS = [("someone jumps straight up in the air", "cmu/jump"),
           ("a person leaps forward with both feet together", "cmu/forward jump"),
           ("a person hops on both feet", "hdm05/hopBothLegs"),
           ("a person throws a punch", "bandai/punch"),
           ("a boxer jabs forward with his fists", "bandai/punch"),
           ("a person kicks with the right leg", "hdm05/kickRFront"),
           ("a person sidesteps to the right", "bandai/walk-right"),
           ("a person jumps", "cmu/jump")]


def reach(joints: np.ndarray) -> float:
    """m: the farthest either wrist gets in front of the neck along the body's facing."""
    from tricmotion.skeleton import JOINT_NAMES

    J = {n: i for i, n in enumerate(JOINT_NAMES)}
    across = joints[:, J["l_hip"]] - joints[:, J["r_hip"]]
    fwd = np.stack([-across[:, 2], np.zeros(len(joints)), across[:, 0]], -1)
    fwd /= np.linalg.norm(fwd, axis=-1, keepdims=True)
    return float(max(((joints[:, J[w]] - joints[:, J["neck"]]) * fwd).sum(-1).max() for w in ("l_wrist", "r_wrist")))


def main() -> None:
    from tricmotion.evaluator import checks
    from tricmotion.pipeline import generate
    from tricmotion.retrieval import side
    from tricmotion.runtime.onnx_model import OnnxModel

    model = OnnxModel("public/models")
    table, _ = checks.load_checks(checks.CHECKS_FILE)
    print("| prompt | label | seconds | without retrieval | with retrieval |")
    print("|---|---|---|---|---|")
    for (prompt, label), seconds in [(p, s) for p in PROMPTS for s in (6.0, None)]:
        seconds = seconds or round(min(table[label].seconds, 9.8), 1)        # the checks' length: the label's median
        ids = model.tokenize(prompt).ids
        cells = []
        for bank in (None, model.bank):
            passed, reaches = 0, []
            for seed in range(3):
                gen = generate(model, ids, max(2.0, seconds), "dpm", 10, 2.0, seed, bank=bank, prompt_side=side(prompt))
                passed += table[label].passes(checks.describe(gen.joints))
                reaches.append(reach(gen.joints))
            extra = f", wrist reach {min(reaches):.2f}-{max(reaches):.2f} m" if "punch" in label else ""
            cells.append(f"{passed}/3{extra}")
        print(f"| {prompt} | {label} | {seconds:g} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
