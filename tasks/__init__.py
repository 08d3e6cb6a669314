"""The simulated kitchen: importing this package registers `KitchenSearch-v1` with gymnasium."""
from tasks.kitchen_env import KitchenSearchEnv  # noqa: F401  (registers the environment)
