"""Object-location memory: the observation store, the location model and the belief over
receptacles. Pure numpy / scikit-learn / sqlite3; receptacles arrive as `Box`es (memory.boxes)."""
from memory.belief import Belief, as_belief, gmm_mass
from memory.boxes import Box, containing
from memory.gmm import LocationGMM, recency_weights
from memory.store import Miss, Observation, ObservationStore

__all__ = ["Belief", "Box", "LocationGMM", "Miss", "Observation", "ObservationStore", "as_belief",
           "containing", "gmm_mass", "recency_weights"]
