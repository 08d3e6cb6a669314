"""A search policy of one's own: the nearest of the likely places.

`NearestLikely` searches, among the places not yet searched, the nearest one whose probability is
at least `share` of the most probable one's: a robot that will not cross the kitchen for a
drawer only slightly more likely than the one beside it. It subclasses
`policies.robot.search.SearchPolicy` and overrides `_choose`, the one choice rule that both the
closed-loop agent (`next`) and the abstract experiment (`plan`) call; `name` is what records and
tables call it when it runs by its class (the spec, `examples.nearest_likely:NearestLikely`, names
it in suites and summaries).
"""
from __future__ import annotations

import numpy as np

from policies.robot.search import SearchPolicy


class NearestLikely(SearchPolicy):
    """The nearest unsearched place with at least `share` of the best unsearched place's probability."""

    name = "nearest-likely"
    share = 0.5

    def _choose(self, p, mask, pos, centers, ids, rng) -> int:
        best = np.where(mask, p, -np.inf).max()
        likely = mask & (p >= self.share * best)
        cost = np.where(likely, self.cost.costs(pos, ids, centers), np.inf)
        return int(np.argmin(cost))
