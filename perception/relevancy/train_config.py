"""The learned relevancy model's training options: a dataclass and its command-line form.

Kept apart from train.py so that building the `hideseek` parser does not import torch."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class TrainConfig:
    steps: int = 3000
    batch: int = 8
    crop: tuple[int, int] = (192, 256)  # (h, w) of the training crops
    lr: float = 2e-3
    weight_decay: float = 1e-4
    warmup: int = 100
    distractors: int = 4
    text_noise: float = 0.02
    dice_weight: float = 0.5
    # LSeg's term: per-pixel softmax cross entropy over every phrase of the step (classes and
    # distractors), so that a pixel's embedding must be nearer its own class than any other's
    ce_weight: float = 0.5
    pos_weight: float = 3.0
    # positives of class c weigh pos_weight * clip((balance_ref / freq_c) ** class_balance, 1, balance_max),
    # freq_c its share of the dataset's pixels: small objects (keys, fork: 1e-4) count up to 15x more
    class_balance: float = 0.5
    balance_ref: float = 0.02
    balance_max: float = 15.0
    scale: tuple[float, float] = (0.8, 1.5)  # random zoom of each batch
    object_crop: float = 0.5  # chance that a view's crop is centred on one of its objects' pixels
    recolour: float = 0.0  # chance that an object of a view is shown in another hue and saturation (train.recolour_objects)
    init: str | None = None  # weights file to start from (fine-tuning); None: random init from the seed
    seed: int = 0
    threads: int = 1
    max_minutes: float | None = None  # stop early (and say so) past this wall time
    stop_at: int | None = None  # stop after this many steps (the schedule still spans `steps`): replays a run cut by max_minutes
    checkpoint_every: int = 500
    arch: str = "scratch"  # the network: "scratch" (learned.RelevancyNet) or "pretrained" (pretrained.py)
    backbone_lr: float = 0.1  # a trained pretrained backbone's learning rate, relative to lr
    model: dict = field(default_factory=dict)  # the network's constructor arguments beyond its defaults

    def network(self) -> dict:
        """The config `learned.build_network` makes the network of a training from scratch from."""
        return {"arch": self.arch, **self.model}


ARCHS = ("scratch", "pretrained")


def add_arguments(p) -> None:
    """The training options, shared by `hideseek train relevancy` and `python -m perception.relevancy.train`."""
    d = TrainConfig()
    p.add_argument("--data", required=True, nargs="+", help="views folder(s) (views.h5) or .h5 file(s), concatenated")
    p.add_argument("--out", required=True, help="weights file to write (the shipped one: perception/relevancy/weights/learned.pt)")
    p.add_argument("--init", default=None, help="weights file to fine-tune from (e.g. the shipped one); default: random init")
    p.add_argument("--steps", type=int, default=d.steps)
    p.add_argument("--batch", type=int, default=d.batch)
    p.add_argument("--lr", type=float, default=d.lr)
    p.add_argument("--warmup", type=int, default=d.warmup)
    p.add_argument("--class-balance", type=float, default=d.class_balance,
                   help="exponent of the rare-class positive weighting (0: off)")
    p.add_argument("--object-crop", type=float, default=d.object_crop,
                   help="chance that a crop is centred on an object")
    p.add_argument("--ce-weight", type=float, default=d.ce_weight,
                   help="weight of the per-pixel softmax cross entropy over phrases (LSeg's loss; 0: off)")
    p.add_argument("--scale", type=float, nargs=2, default=list(d.scale), metavar=("LO", "HI"),
                   help="random zoom range of each batch (above 1: objects larger, as in the loop's close looks)")
    p.add_argument("--recolour", type=float, default=d.recolour,
                   help="chance that an object of a view is shown in another hue and saturation, its shape kept "
                        "(so the model learns more than an object's colour; default %(default)s)")
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--threads", type=int, default=d.threads, help="torch threads (results depend on it slightly)")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="stop early past this wall time (breaks exact reproducibility)")
    p.add_argument("--stop-at", type=int, default=None,
                   help="stop after this many steps, the learning-rate schedule still spanning --steps "
                        "(replays exactly a run that --max-minutes cut short: its steps_done)")
    p.add_argument("--widths", type=int, nargs=5, default=None, metavar="C",
                   help="from scratch: the encoder's channels at strides 2, 4, 8, 16, 32 (default: RelevancyNet's)")
    p.add_argument("--depth", type=int, nargs=4, default=None, metavar="N",
                   help="from scratch: blocks in the encoder's stages at strides 4, 8, 16, 32 (default: RelevancyNet's)")
    p.add_argument("--decoder", type=int, default=None, help="from scratch: the decoder's channels (default: RelevancyNet's)")
    p.add_argument("--arch", choices=ARCHS, default=d.arch,
                   help="the network: scratch (the learned backend's, from random weights) or pretrained (the "
                        "NanoDet backbone with a decoder: the pretrained backend's)")
    p.add_argument("--finetune", action="store_true",
                   help="--arch pretrained: train the backbone too (default: frozen, only the decoder and phrase side learn)")
    p.add_argument("--random-init", action="store_true",
                   help="--arch pretrained: the backbone's weights drawn afresh (the control of what pretraining adds: "
                        "frozen random features, or with --finetune the architecture trained from scratch)")
    p.add_argument("--backbone-lr", type=float, default=d.backbone_lr,
                   help="a trained backbone's learning rate relative to --lr (default %(default)s)")
    p.add_argument("--plot", default=None, help="loss curve PNG (default: next to --out as <name>.loss.png)")


def config_from_args(a) -> TrainConfig:
    """The TrainConfig of parsed `add_arguments` options (ValueError on nonsense)."""
    if a.steps < 1 or a.batch < 1:
        raise ValueError("--steps and --batch must be at least 1")
    if not 0 < a.scale[0] <= a.scale[1]:
        raise ValueError("--scale needs 0 < LO <= HI")
    if not 0 <= a.recolour <= 1:
        raise ValueError(f"--recolour is a chance in [0, 1], got {a.recolour}")
    if a.stop_at is not None and not 1 <= a.stop_at <= a.steps:
        raise ValueError("--stop-at must be between 1 and --steps")
    model = {k: (list(v) if isinstance(v, list) else v) for k, v in
             (("widths", a.widths), ("depth", a.depth), ("decoder", a.decoder)) if v is not None}
    if a.arch == "pretrained":
        if a.widths or a.depth:
            raise ValueError("--widths and --depth shape the scratch network; the pretrained one has NanoDet's backbone")
        model.update({k: True for k, v in (("finetune", a.finetune),) if v})
        if a.random_init:
            model["pretrained"] = False
    elif a.finetune or a.random_init:
        raise ValueError("--finetune and --random-init are options of --arch pretrained")
    if a.backbone_lr <= 0:
        raise ValueError("--backbone-lr must be positive")
    if model and a.init:
        raise ValueError("--widths, --depth and --decoder shape a model trained from scratch; --init takes the "
                         "shape of the weights it starts from")
    if any(x < 1 for v in model.values() if not isinstance(v, bool) for x in (v if isinstance(v, list) else [v])):
        raise ValueError("--widths, --depth and --decoder must be positive")
    return TrainConfig(steps=a.steps, batch=a.batch, lr=a.lr, warmup=a.warmup, class_balance=a.class_balance,
                      object_crop=a.object_crop, recolour=a.recolour, ce_weight=a.ce_weight, scale=tuple(a.scale), seed=a.seed, threads=a.threads,
                      max_minutes=a.max_minutes, stop_at=a.stop_at, init=a.init, model=model, arch=a.arch,
                      backbone_lr=a.backbone_lr)
