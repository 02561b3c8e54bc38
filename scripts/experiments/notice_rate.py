"""How often the page's "far from what the model knows" notice fires (docs/retrieval.md, "What the model knows").

    python scripts/experiments/notice_rate.py [--model public/models]

For the 180 user-style prompts of the action checks (evaluator/action_prompts.json, 3 per label; not
used to calibrate the threshold) and for prompts of actions the data lacks: each prompt's best caption
similarity (retrieval.retrieve, the bundle's text encoder and bank), whether it gets the notice, and
whether retrieval lands on the prompt's own label. Prints the counts and the flagged prompts.
"""
import argparse

UNSEEN = ["a person sits down on a chair", "someone does a cartwheel", "a person swims the breaststroke",
          "a man climbs a rope", "someone rides a unicycle", "a person plays the violin", "a woman does yoga",
          "a person mops the floor"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", default="public/models")
    args = p.parse_args()
    from tricmotion.evaluator import checks
    from tricmotion.pipeline import sentence_of
    from tricmotion.retrieval import retrieve, side
    from tricmotion.runtime.onnx_model import OnnxModel

    model = OnnxModel(args.model)
    bank = model.bank
    if bank is None:
        raise SystemExit(f"{args.model} has no motion bank (tricmotion export --bank-only --out {args.model})")

    def hit(prompt: str):
        return retrieve(bank, sentence_of(model.encode(model.tokenize(prompt).ids))[0], side(prompt), 0)

    users = [(label, q) for label, qs in checks.load_prompts().items() for q in qs]
    flagged, right = [], 0
    for label, q in users:
        h = hit(q)
        right += bank.labels[h.label] == label
        if h.similarity < bank.novelty_threshold:
            flagged.append((h.similarity, label, q))
    print(f"threshold {bank.novelty_threshold:.3f}; user-style prompts flagged: {len(flagged)} of {len(users)} "
          f"({len(flagged) / len(users):.1%}); retrieval on the prompt's own label: {right} of {len(users)}")
    for s, label, q in sorted(flagged):
        print(f"  {s:.3f}  {label}: {q!r}")
    unseen = [(hit(q).similarity, q) for q in UNSEEN]
    print(f"prompts of actions the data lacks flagged: {sum(s < bank.novelty_threshold for s, _ in unseen)} of {len(unseen)}")
    for s, q in unseen:
        print(f"  {s:.3f} {'notice' if s < bank.novelty_threshold else 'NO NOTICE'}  {q!r}")


if __name__ == "__main__":
    main()
