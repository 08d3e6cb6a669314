"""The simulated kitchen. Importing the package is cheap: `tasks.kitchen_env` (ManiSkill, torch)
registers `KitchenSearch-v1` when it is imported, which `gym.make("tasks.kitchen_env:KitchenSearch-v1")`
(`tasks.make.make_env`) does by itself, so that command lines can check their input first."""
