"""The blind prior shipped with the package, learned from development houses only.

``python -m obsgraph.bench.answer_prior [--out FILE]`` regenerates
``obsgraph/reasoning/priors/embedded.json``: the question–answer pairs the embedded question
generator makes for houses 3000–3099 (12 questions a house, question seed 0, as the benchmarks
ask them), folded by :func:`~obsgraph.reasoning.priors.learn_answer_prior`. Reporting houses
(1000+) are never read. A test checks that the shipped file is exactly this.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from obsgraph.bench.em_eqa import DEVELOPMENT_SEED
from obsgraph.envs.embedded.house import generate_house
from obsgraph.envs.embedded.questions import QuestionConfig, generate_questions
from obsgraph.reasoning.priors import AnswerPrior, learn_answer_prior

__all__ = ["PRIOR_HOUSES", "PRIOR_QUESTIONS_PER_HOUSE", "development_prior", "main"]

#: Development houses the prior is learned from.
PRIOR_HOUSES = 100
#: Questions generated per house (the benchmarks' setting).
PRIOR_QUESTIONS_PER_HOUSE = 12


def development_prior(houses: int = PRIOR_HOUSES, seed: int = DEVELOPMENT_SEED) -> AnswerPrior:
    """The prior of the generated questions of houses ``seed .. seed + houses - 1``."""
    pairs = []
    for house_seed in range(seed, seed + houses):
        questions = generate_questions(
            generate_house(house_seed), n=PRIOR_QUESTIONS_PER_HOUSE, seed=0, config=QuestionConfig()
        )
        pairs += [(q.text, q.answer) for q in questions]
    source = f"embedded houses {seed}..{seed + houses - 1}, {len(pairs)} questions"
    return learn_answer_prior(pairs, source)


def main() -> None:
    """Write the development prior (``--out``, default the package's file)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = Path(__file__).resolve().parents[1] / "reasoning" / "priors" / "embedded.json"
    parser.add_argument("--out", type=Path, default=default)
    args = parser.parse_args()
    args.out.write_text(json.dumps(development_prior().to_json_dict(), indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
