"""The project's seed sets: development, data and evaluation, disjoint by construction.

Every reset seed (and every generator seed that makes data) belongs to exactly one set:

* :data:`DEVELOPMENT` ``[0, 10**6)``: tests, tuning, examples, the reward audit, the RL trainer's
  ``EvalCallback`` and final evaluation, the README's quick looks.
* :data:`EVALUATION` ``[10**6, 2 * 10**6)``: pre-registered for the study (``usan-gym evaluate`` and
  ``usan-gym report`` start here unless ``--seed`` is given). Nothing is tuned, trained or selected on it.
* :data:`DATA` ``[10**10, 10**12)``: worlds and generators that make training data: image datasets,
  formation data, the RL training envs' first resets.

Generators that make training data call :func:`check_not_evaluation` on every seed they will use, so
that no training world is an evaluation world (tested).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class SeedSet:
    """A half-open range of seeds ``[start, stop)`` with a name.

    Attributes:
        name: "development", "evaluation" or "data".
        start: First seed.
        stop: One past the last seed.
    """

    name: str
    start: int
    stop: int

    def __contains__(self, seed: object) -> bool:
        return isinstance(seed, int) and self.start <= seed < self.stop

    def seed(self, offset: int) -> int:
        """The ``offset``-th seed of the set.

        Raises:
            ValueError: ``offset`` negative or past the set's end.
        """
        if not 0 <= offset < self.stop - self.start:
            raise ValueError(f"offset {offset} is outside the {self.name} seed set (size {self.stop - self.start})")
        return self.start + offset

    def __str__(self) -> str:
        return f"{self.name} [{self.start}, {self.stop})"


DEVELOPMENT = SeedSet("development", 0, 10**6)
EVALUATION = SeedSet("evaluation", 10**6, 2 * 10**6)
DATA = SeedSet("data", 10**10, 10**12)
SEED_SETS: tuple[SeedSet, ...] = (DEVELOPMENT, EVALUATION, DATA)


def seed_set_of(seed: int) -> SeedSet | None:
    """The set ``seed`` belongs to, or None (a seed in none of them)."""
    return next((s for s in SEED_SETS if int(seed) in s), None)


def check_not_evaluation(seeds: Iterable[int] | int, what: str) -> None:
    """Refuse evaluation seeds for ``what`` (a dataset, a training run).

    Raises:
        ValueError: Naming ``what`` and the first evaluation seed.
    """
    for seed in [seeds] if isinstance(seeds, int) else seeds:
        if int(seed) in EVALUATION:
            raise ValueError(f"{what}: seed {int(seed)} is an evaluation seed ({EVALUATION}); training data and "
                             f"tuning must not see evaluation worlds (see usan_gym.seeds)")
