"""Object-location memory: the observation store (`memory.store`), the location model
(`memory.gmm`), the belief over receptacles (`memory.belief`), the belief for one object from the
store with forgetting and a prior (`memory.recall`) and the one oriented `Box` (`memory.boxes`).
Pure numpy / scikit-learn / sqlite3.

Nothing is imported here, so that `memory.boxes` (which tasks/ and perception/ use) stays cheap:
import the submodule you need.
"""
