"""Phrasings the learned relevancy model trains on, and those it is evaluated on but never sees.

Keys are the class names the views dataset labels pixels with (objects, the catalogue's other
categories, then furniture kinds).
HELDOUT holds the catalogue's last phrasing of each object plus the names the issue asks about
("cellphone", "the red fruit", "my keys"); none of them occurs in TRAIN. DISTRACTORS name things no
kitchen here contains: trained as all-negative so that an absent thing gets low relevancy.
"""
from __future__ import annotations

# The objects the robot is asked for (tasks.objects.OBJECT_NAMES; perception does not import tasks):
# what training centres its object crops on and recolours, and what the recolour probe repaints.
OBJECTS: tuple[str, ...] = ("apple", "tomato", "lettuce", "potato", "bowl", "mug", "fork", "bottle", "bread", "keys",
                            "wallet", "phone", "sponge")

TRAIN: dict[str, tuple[str, ...]] = {
    "apple": ("apple", "red apple", "an apple", "apple fruit"),  # not "fruit": the lemon is one too
    "tomato": ("tomato", "ripe tomato", "red tomato", "a tomato", "cherry tomato"),
    "lettuce": ("lettuce", "head of lettuce", "salad", "lettuce head", "green lettuce"),
    "potato": ("potato", "brown potato", "spud", "a potato", "raw potato"),
    "bowl": ("bowl", "white bowl", "dish", "a bowl", "soup bowl"),
    "mug": ("mug", "coffee mug", "cup", "a mug", "tea mug"),
    "fork": ("fork", "metal fork", "cutlery", "a fork", "dinner fork"),
    "bottle": ("bottle", "glass bottle", "water bottle", "a bottle", "drink bottle"),
    "bread": ("bread", "loaf of bread", "loaf", "bread loaf", "white bread"),
    "keys": ("keys", "key ring", "house keys", "a bunch of keys", "key"),
    "wallet": ("wallet", "leather wallet", "purse", "a wallet", "brown wallet"),
    "phone": ("phone", "smartphone", "a phone", "telephone", "iphone"),
    "sponge": ("sponge", "kitchen sponge", "scrubber", "a sponge", "cleaning sponge"),
    # the catalogue's other categories: the new world's clutter (tasks/world.py), queried by the bench
    "lemon": ("lemon", "a lemon", "yellow lemon", "citrus fruit"),
    "can": ("can", "tin can", "food can", "a can", "soda can"),
    "box": ("box", "food box", "cardboard box", "a box", "gelatin box"),
    "hammer": ("hammer", "claw hammer", "a hammer", "tool"),
    "milk": ("milk", "milk carton", "carton of milk", "a carton of milk"),
    "cereal": ("cereal", "cereal box", "box of cereal", "breakfast cereal"),
    "kettle": ("kettle", "tea kettle", "water kettle", "a kettle"),
    "thermos": ("thermos", "flask", "vacuum flask", "a thermos"),
    "laptop": ("laptop", "laptop computer", "a laptop", "notebook computer"),
    "ball": ("ball", "toy ball", "a ball", "soccer ball"),
    "cutting_board": ("cutting board", "chopping board", "wooden board", "a cutting board"),
    "duck": ("duck", "rubber duck", "toy duck", "bath duck", "a rubber duck"),
    "camera": ("camera", "video camera", "movie camera", "a camera"),
    "cabinet": ("cabinet", "cupboard", "kitchen cabinet"),
    "drawer": ("drawer", "kitchen drawer", "drawers"),
    "fridge": ("fridge", "refrigerator", "the fridge"),
    "countertop": ("countertop", "kitchen counter", "counter"),
    "shelf": ("shelf", "wall shelf", "a shelf"),
    "table": ("table", "dining table", "kitchen table"),
    "floor": ("floor", "the floor", "ground"),
    "wall": ("wall", "the wall", "walls"),
    "robot": ("robot", "the robot", "robot arm"),
}

HELDOUT: dict[str, tuple[str, ...]] = {
    "apple": ("the red fruit",),
    "tomato": ("vegetable",),
    "lettuce": ("green leafy vegetable",),
    "potato": ("tuber",),
    "bowl": ("cereal bowl",),
    "mug": ("blue cup",),
    "fork": ("silverware",),
    "bottle": ("clear bottle",),
    "bread": ("baguette",),
    "keys": ("car keys", "my keys"),
    "wallet": ("billfold",),
    "phone": ("cellphone", "mobile phone"),
    "sponge": ("dish sponge",),
    "lemon": ("lime-like fruit",),
    "can": ("canned food",),
    "box": ("packet",),
    "hammer": ("tool for nails",),
    "milk": ("a pint of milk",),
    "cereal": ("cornflakes",),
    "kettle": ("electric kettle",),
    "thermos": ("thermos flask",),
    "laptop": ("computer",),
    "ball": ("sports ball",),
    "cutting_board": ("chopping block",),
    "duck": ("squeaky toy",),
    "camera": ("camcorder",),
}

# Phrasings neither trained nor held out, for choosing how the model embeds phrasings it never
# trained on (learned.ANCHOR_TEMPERATURE), on layouts 0-99: the held-out ones stay a test.
VALIDATION: dict[str, tuple[str, ...]] = {
    "apple": ("the apple", "juicy apple"),
    "tomato": ("the tomato", "plum tomato"),
    "lettuce": ("romaine", "iceberg lettuce"),
    "potato": ("the potato", "russet potato"),
    "bowl": ("the bowl", "mixing bowl"),
    "mug": ("the mug", "ceramic mug"),
    "fork": ("the fork", "table fork"),
    "bottle": ("the bottle", "plastic bottle"),
    "bread": ("the bread", "sliced bread"),
    "keys": ("the keys", "keychain"),
    "wallet": ("the wallet", "money clip"),
    "phone": ("the phone", "handset"),
    "sponge": ("the sponge", "scouring pad"),
    "lemon": ("the lemon", "ripe lemon"),
    "can": ("the can", "aluminium can"),
    "box": ("the box", "small box"),
    "hammer": ("the hammer", "carpenter's hammer"),
    "milk": ("the milk", "milk jug"),
    "cereal": ("the cereal", "cereal packet"),
    "kettle": ("the kettle", "stovetop kettle"),
    "thermos": ("the thermos", "insulated flask"),
    "laptop": ("the laptop", "portable computer"),
    "ball": ("the ball", "round ball"),
    "cutting_board": ("the cutting board", "kitchen board"),
    "duck": ("the duck", "plastic duck"),
    "camera": ("the camera", "film camera"),
}

DISTRACTORS: tuple[str, ...] = (
    "banana", "vase", "scissors", "shoe", "cat", "book", "pen", "toothbrush", "remote control",
    "potted plant", "towel", "umbrella", "teddy bear", "candle", "guitar", "clock", "glasses",
    "orange", "carrot", "knife", "spoon", "plate", "pan", "lamp",
)
# Held-out absent things, for tests and the bench (never trained), chosen far (cosine < 0.55 in
# MiniLM) from every trained and held-out phrase (television and basketball were, until the laptop's
# "computer" and the ball came). NEAR_MISS are absent things close to a present one ("pineapple" is
# 0.70 from "fruit"): reported by the bench, not required to stay dark.
ABSENT: tuple[str, ...] = ("piano", "sofa", "sock", "bicycle helmet")
NEAR_MISS: tuple[str, ...] = ("pineapple", "a mandarin")


def all_phrases() -> list[str]:
    """Every phrase the shipped weights carry a cached text embedding for."""
    out: list[str] = []
    for d in (TRAIN, HELDOUT):
        for v in d.values():
            out.extend(v)
    out.extend(DISTRACTORS)
    out.extend(ABSENT)
    out.extend(NEAR_MISS)
    return list(dict.fromkeys(out))
