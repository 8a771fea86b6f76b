"""The thesis' reported accuracies (Tables 4.1-4.7), to print beside ours."""

from __future__ import annotations

TABLE_4_1 = {  # baseline, per setting: (two-attribute, three-attribute)
    "random": (0.9698, 0.9694),
    "1": (0.9752, 0.9754),
    "2": (0.9743, 0.9708),
    "3": (0.9685, 0.9683),
    "4": (0.9675, 0.9667),
}
TABLE_4_2 = {  # two-attribute world: (R, R+Q, Q)
    "random": (0.9478, 0.9522, 0.9725),
    "1": (0.9244, 0.9352, 0.9738),
    "2": (0.8955, 0.9302, 0.9720),
    "3": (0.8825, 0.9203, 0.9684),
    "4": (0.8771, 0.9234, 0.9622),
}
TABLE_4_5 = {  # two-attribute world, setting 2: (colour dist, type dist) -> (UP, UP+Q)
    ("flat", "flat"): (0.8775, 0.9424),
    ("skewed", "flat"): (0.9343, 0.9554),
    ("flat", "skewed"): (0.9032, 0.9392),
    ("skewed", "skewed"): (0.9509, 0.9568),
}


def thesis_accuracy(
    world: str, strategy: str, setting: str, translator: bool, dists: dict[str, str]
) -> tuple[float, str] | None:
    """The thesis' figure for a row and the table it comes from, or None."""
    if translator:
        if (
            world == "two"
            and strategy == "up+q"
            and setting == "2"
            and dists.get("colour") == dists.get("type") == "skewed"
        ):
            return 0.9441, "4.7"
        return None
    if strategy == "baseline":
        return TABLE_4_1[setting][0 if world == "two" else 1], "4.1"
    if world == "two" and strategy in ("r", "r+q", "q"):
        return TABLE_4_2[setting][("r", "r+q", "q").index(strategy)], "4.2"
    if world == "three" and strategy == "q" and setting == "2":
        return 0.9660, "4.3"
    # the preference tables hold users with a given (flat or skewed) distribution per class: a uniform simulated
    # user (no distribution given) is its own setting, compared with nothing
    if world == "two" and strategy in ("up", "up+q") and setting == "2" and "colour" in dists and "type" in dists:
        key = (dists["colour"], dists["type"])
        return TABLE_4_5[key][0 if strategy == "up" else 1], "4.5"
    if (
        world == "three"
        and strategy == "up+q"
        and setting == "2"
        and all(dists.get(c) == "skewed" for c in ("colour", "type", "material"))
    ):
        return 0.9505, "4.6"
    return None
