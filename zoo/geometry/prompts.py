"""Text prompts of shapes from a fixed grammar: the pre-grasp paper's text condition, offline.

A shape's words come from its generator's parameters (``mesh.metadata["parameters"]``,
:data:`zoo.geometry.shapes.PARAMETER_KEYS`) and from its occupancy grid's bounding box, so that
the words a sample is checked against (:func:`height_word`) are read off a grid the same way:

============  ==========================================================================
slot          words (and when)
============  ==========================================================================
size          ``thin``: the grid's smallest side <= 0.3 of its largest;
              ``bulky``: >= 0.75
height        ``tall``: height >= 1.5 x the wider horizontal side; ``flat``: <= 0.6 x
footprint     ``narrow``: the narrower horizontal side <= 0.5 x the wider (not for flat)
detail        boxes: ``rounded``, ``chamfered``, ``tapered``; superquadrics: ``boxy``,
              ``round``, ``pointed``, ``soft``, ``tapered``; revolution: ``oval`` (elliptic)
noun          revolution: its kind (``bottle``, ``can``, ``jar``, ``vase``, ``bowl``, ``mug``);
              ``box``; superquadric: ``blob``; composite: ``mug``, ``bottle``, ``stack``;
              a user's mesh or grid: its folder's name (the unknown token if not a word here)
parts         composite only: ``with a handle``; ``with a neck`` (``and a cap``);
              ``of two parts`` / ``of three parts``
============  ==========================================================================

Three phrasings a shape, in this order (slots left empty drop out)::

    a <size> <height> <footprint> <detail> <noun> <parts>        "a tall narrow bottle"
    a <noun> <parts> that is <height> and <detail>               "a box that is flat and rounded"
    the <detail> <size> <noun> <parts>                           "the oval thin can"

The vocabulary (:data:`VOCABULARY`) is the grammar's words, fixed here before any data exists,
plus ``<pad>`` (id 0) and ``<unk>`` (id 1): a word outside it becomes ``<unk>``
(:func:`tokenize` reports which). The held-out family's part words (``handle``, ``neck``,
``cap``, ``stack``, ``parts``, ...) never occur in the training families' prompts.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import numpy as np

PAD, UNK = "<pad>", "<unk>"
SIZE_WORDS = ("thin", "bulky")
HEIGHT_WORDS = ("tall", "flat")
FOOTPRINT_WORDS = ("narrow",)
DETAIL_WORDS = ("rounded", "chamfered", "tapered", "boxy", "round", "pointed", "soft", "oval")
NOUNS = ("bottle", "can", "jar", "vase", "bowl", "mug", "box", "blob", "stack")
PART_WORDS = ("with", "handle", "neck", "cap", "of", "two", "three", "parts")
GLUE_WORDS = ("a", "an", "the", "that", "is", "and")
VOCABULARY: tuple[str, ...] = (
    PAD,
    UNK,
    *GLUE_WORDS,
    *SIZE_WORDS,
    *HEIGHT_WORDS,
    *FOOTPRINT_WORDS,
    *DETAIL_WORDS,
    *NOUNS,
    *PART_WORDS,
)
TOKEN_IDS: dict[str, int] = {word: i for i, word in enumerate(VOCABULARY)}
PAD_ID, UNK_ID = TOKEN_IDS[PAD], TOKEN_IDS[UNK]
#: tokens a prompt holds (padded with ``<pad>``); every grammar phrasing fits
MAX_TOKENS = 16
N_PHRASINGS = 3
#: :func:`height_word`'s classes, the attribute a sample is checked against
HEIGHT_CLASSES = ("", "tall", "flat")

_NOUN_OF_KIND = {
    "superquadric": "blob",
    "mug_with_handle": "mug",
    "bottle_with_neck": "bottle",
}


def grid_extents(grid: np.ndarray) -> np.ndarray:
    """The occupied bounding box's sides ``(3,)`` (x, y, z) in voxels of a grid ``(R, R, R)``
    indexed ``[x, y, z]``; zeros for an empty grid."""
    grid = np.asarray(grid) >= 0.5
    sides = []
    for axis in range(3):
        occupied = np.flatnonzero(grid.any(axis=tuple(a for a in range(3) if a != axis)))
        sides.append(occupied[-1] - occupied[0] + 1 if len(occupied) else 0)
    return np.asarray(sides, dtype=np.float64)


def prompt_height(ids: Sequence[int] | np.ndarray) -> int:
    """The height class a prompt asks for (an index into :data:`HEIGHT_CLASSES`): its first
    ``tall`` or ``flat``, 0 for a prompt with neither (the third phrasing never has one)."""
    for i in np.asarray(ids).reshape(-1):
        word = VOCABULARY[int(i)]
        if word in HEIGHT_WORDS:
            return HEIGHT_CLASSES.index(word)
    return 0


def height_word(extents: Sequence[float]) -> str:
    """``"tall"``, ``"flat"`` or ``""`` from bounding-box sides ``(x, y, z)`` (z up)."""
    x, y, z = (float(e) for e in extents)
    wide = max(x, y)
    if wide <= 0 or z <= 0:
        return ""
    if z >= 1.5 * wide:
        return "tall"
    if z <= 0.6 * wide:
        return "flat"
    return ""


def proportion_words(extents: Sequence[float]) -> dict[str, str]:
    """The ``size``, ``height`` and ``footprint`` slots from bounding-box sides ``(x, y, z)``."""
    x, y, z = (float(e) for e in extents)
    longest, shortest = max(x, y, z), min(x, y, z)
    height = height_word(extents)
    size = ""
    if longest > 0:
        size = (
            "thin" if shortest <= 0.3 * longest else "bulky" if shortest >= 0.75 * longest else ""
        )
    footprint = "narrow" if height != "flat" and min(x, y) <= 0.5 * max(x, y) else ""
    return {"size": size, "height": height, "footprint": footprint}


def _details(parameters: Mapping[str, object]) -> list[str]:
    words = []
    if parameters.get("style") in ("rounded", "chamfered"):
        words.append(str(parameters["style"]))
    if parameters.get("roundness"):
        words.append(str(parameters["roundness"]))
    if parameters.get("tapered"):
        words.append("tapered")
    if parameters.get("elliptic"):
        words.append("oval")
    return words


def _parts(parameters: Mapping[str, object]) -> str:
    kind = parameters.get("kind")
    if kind == "mug_with_handle":
        return "with a handle"
    if kind == "bottle_with_neck":
        return "with a neck and a cap" if parameters.get("cap") else "with a neck"
    if kind == "stack":
        return f"of {'two' if parameters.get('parts', 2) == 2 else 'three'} parts"
    return ""


def _article(words: list[str]) -> str:
    return "an" if words and words[0][0] in "aeiou" else "a"


def _join(*parts: str | Sequence[str]) -> str:
    words: list[str] = []
    for part in parts:
        words.extend(part.split() if isinstance(part, str) else part)
    return " ".join(w for w in words if w)


def shape_prompts(parameters: Mapping[str, object], extents: Sequence[float]) -> list[str]:
    """The :data:`N_PHRASINGS` prompts of one shape (module docstring), from its generator's
    ``parameters`` (``kind`` and the rest; a user's file has only ``family``) and its grid's
    bounding-box sides ``extents (3,)``. Deterministic: no random number is drawn."""
    kind = str(parameters.get("kind") or parameters.get("family") or UNK)
    noun = _NOUN_OF_KIND.get(kind, kind)
    if noun not in TOKEN_IDS:
        noun = UNK
    slots = proportion_words(extents)
    details = _details(parameters)
    parts = _parts(parameters)
    first = [slots["size"], slots["height"], slots["footprint"], *details, noun]
    first = [w for w in first if w]
    qualities = [w for w in (slots["height"], *details) if w]
    second = _join("a", noun, parts)
    if qualities:
        second = _join(second, "that is", " and ".join(qualities))
    third = _join("the", *details, slots["size"], noun, parts)
    return [_join(_article(first), first, parts), second, third]


def tokenize(prompt: str, length: int = MAX_TOKENS) -> tuple[np.ndarray, list[str]]:
    """Token ids ``(length,)`` int64 of a prompt (lower-cased, split on anything but letters,
    padded with ``<pad>``), and the words outside :data:`VOCABULARY` (each became ``<unk>``).

    Raises:
        ValueError: more words than ``length``, or none.
    """
    words = re.findall(r"[a-z]+", prompt.lower())
    if not words:
        raise ValueError(f"prompt {prompt!r} has no words")
    if len(words) > length:
        raise ValueError(f"prompt {prompt!r} has {len(words)} words; at most {length} fit")
    ids = np.full(length, PAD_ID, dtype=np.int64)
    ids[: len(words)] = [TOKEN_IDS.get(w, UNK_ID) for w in words]
    return ids, [w for w in words if w not in TOKEN_IDS]


def detokenize(ids: Sequence[int] | np.ndarray) -> str:
    """The prompt of token ids (padding dropped; an unknown word reads ``<unk>``)."""
    return " ".join(VOCABULARY[int(i)] for i in np.asarray(ids).reshape(-1) if int(i) != PAD_ID)
