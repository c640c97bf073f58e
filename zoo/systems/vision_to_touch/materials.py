"""Procedural surface materials with tactile properties: zoo's stand-in for the Vision2Touch
paper's Surface Property Synesthesia data (421 materials photographed at several angles, 15
properties measured with a BioTac at 5 locations).

A material is a handful of latent parameters (:class:`Material`), drawn within the ranges of its
material type (:data:`MATERIAL_TYPES`). Its surface is a periodic height field (a macro texture,
a regular grating blended with band-limited noise by ``regularity``, plus a micro texture of
band-limited noise) shaded by numpy under a diffuse light and viewed from a camera rolled by an
angle about the surface's x axis (:func:`render_view`).

Its 15 properties (:data:`PROPERTY_NAMES`, SynTouch's dimensions as the paper names them, each
0-100) are the documented functions of :data:`PROPERTY_FORMULAS` of the latent parameters at 5
locations (:data:`LOCATIONS`), each location's parameters jittered on their own
(:func:`measure_properties`), with Gaussian measurement noise. Texture properties (``mTX``,
``mRG``, ``mCO``, ``uRO``, ``uCO``) are visible in the image; compliance, tack and the thermal
properties only through what the material type also sets (colour, specularity), as in the paper.
By default a type has its own colour, so the type can be read off the colour;
``colour="independent"`` (:data:`COLOUR_MODES`) takes that cue away.

=========  ==============================  ===============================================
property   SynTouch dimension              × 100 of (latent parameters at the location)
=========  ==============================  ===============================================
fRS        sliding resistance              0.6 friction + 0.4 micro_amp
cDF        local deformation               0.8 compliance + 0.2 macro_amp
tCO        thermal cooling                 thermal
cYD        yielding                        compliance (0.5 + 0.5 macro_amp)
aTK        adhesive tack                   (0.5 compliance + 0.5 friction)(1 - 0.6 micro_amp)
mTX        macrotexture                    macro_amp
cCM        compliance                      compliance
cDP        damping                         0.7 compliance + 0.3 (1 - specularity)
cRX        relaxation                      compliance²
mRG        macrotexture regularity         regularity
mCO        macrotexture coarseness         1 - macro_freq
uRO        microtexture roughness          micro_amp
tPR        thermal persistence             0.7 thermal + 0.3 (1 - compliance)
uCO        microtexture coarseness         1 - micro_freq
fST        stiction                        0.7 friction + 0.3 (1 - micro_amp)
=========  ==============================  ===============================================

numpy and scipy only; every random number comes from the generator handed in.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import astuple, dataclass, fields
from typing import Literal, get_args

import numpy as np
from scipy.ndimage import map_coordinates

#: the paper's 15 tactile properties, in the order of its Table 1
PROPERTY_NAMES = (
    "fRS", "cDF", "tCO", "cYD", "aTK", "mTX", "cCM", "cDP",
    "cRX", "mRG", "mCO", "uRO", "tPR", "uCO", "fST",
)  # fmt: skip
#: measured locations a material: each draws its own jitter of the material's parameters
#: (:func:`measure_properties`), as a BioTac's contacts sample a surface at several places
LOCATIONS = 5
#: a conductivity level per thermal class (the latent ``thermal`` is drawn around it)
THERMAL_CLASSES = {"insulating": 0.15, "medium": 0.5, "conducting": 0.85}


@dataclass(frozen=True)
class Material:
    """A material's latent parameters, each in [0, 1] (colour: RGB in [0, 1]).

    Attributes:
        macro_freq: macro texture frequency (0: 2 cycles across the patch, 1: 10).
        macro_amp: macro texture relief.
        micro_freq: micro texture frequency (0: 14 cycles, 1: 40).
        micro_amp: micro texture relief.
        regularity: 1 a regular grating, 0 irregular noise.
        specularity: strength and sharpness of the highlight.
        compliance: softness (invisible in the image itself).
        friction: surface friction (invisible).
        thermal: thermal conductivity (invisible; drawn around the type's class).
        orientation: the grating's direction (0-1 of a half turn).
        red, green, blue: base colour.
    """

    macro_freq: float
    macro_amp: float
    micro_freq: float
    micro_amp: float
    regularity: float
    specularity: float
    compliance: float
    friction: float
    thermal: float
    orientation: float
    red: float
    green: float
    blue: float

    def array(self) -> np.ndarray:
        """The parameters as a ``(13,)`` float32 vector, in field order."""
        return np.asarray(astuple(self), dtype=np.float32)


#: latent parameter names, the order of :meth:`Material.array`
LATENT_NAMES = tuple(f.name for f in fields(Material))

#: per property: its function of the latent parameters (a dict of arrays), in [0, 1]
PROPERTY_FORMULAS: dict[str, Callable[[dict[str, np.ndarray]], np.ndarray]] = {
    "fRS": lambda p: 0.6 * p["friction"] + 0.4 * p["micro_amp"],
    "cDF": lambda p: 0.8 * p["compliance"] + 0.2 * p["macro_amp"],
    "tCO": lambda p: p["thermal"],
    "cYD": lambda p: p["compliance"] * (0.5 + 0.5 * p["macro_amp"]),
    "aTK": lambda p: (0.5 * p["compliance"] + 0.5 * p["friction"]) * (1 - 0.6 * p["micro_amp"]),
    "mTX": lambda p: p["macro_amp"],
    "cCM": lambda p: p["compliance"],
    "cDP": lambda p: 0.7 * p["compliance"] + 0.3 * (1 - p["specularity"]),
    "cRX": lambda p: p["compliance"] ** 2,
    "mRG": lambda p: p["regularity"],
    "mCO": lambda p: 1 - p["macro_freq"],
    "uRO": lambda p: p["micro_amp"],
    "tPR": lambda p: 0.7 * p["thermal"] + 0.3 * (1 - p["compliance"]),
    "uCO": lambda p: 1 - p["micro_freq"],
    "fST": lambda p: 0.7 * p["friction"] + 0.3 * (1 - p["micro_amp"]),
}
assert tuple(PROPERTY_FORMULAS) == PROPERTY_NAMES


@dataclass(frozen=True)
class MaterialType:
    """The ranges a type's materials draw their parameters from (uniform within each), its
    thermal class and its base colour (jittered, :func:`draw_material`)."""

    ranges: dict[str, tuple[float, float]]
    thermal: str
    colour: tuple[float, float, float]


def _type(thermal: str, colour: tuple[float, float, float], **ranges: tuple[float, float]):
    return MaterialType(ranges, thermal, colour)


#: the material types; :data:`HELDOUT_TYPES` are never seen in training by default
MATERIAL_TYPES: dict[str, MaterialType] = {
    "fabric": _type(
        "insulating", (0.55, 0.35, 0.45), macro_freq=(0.5, 0.9), macro_amp=(0.2, 0.5),
        micro_freq=(0.5, 0.9), micro_amp=(0.4, 0.8), regularity=(0.6, 1.0),
        specularity=(0.0, 0.15), compliance=(0.5, 0.9), friction=(0.5, 0.8),
    ),
    "wood": _type(
        "insulating", (0.6, 0.42, 0.25), macro_freq=(0.1, 0.5), macro_amp=(0.2, 0.6),
        micro_freq=(0.3, 0.7), micro_amp=(0.2, 0.5), regularity=(0.4, 0.8),
        specularity=(0.1, 0.35), compliance=(0.05, 0.25), friction=(0.3, 0.6),
    ),
    "metal": _type(
        "conducting", (0.62, 0.64, 0.66), macro_freq=(0.3, 1.0), macro_amp=(0.0, 0.25),
        micro_freq=(0.6, 1.0), micro_amp=(0.0, 0.3), regularity=(0.5, 1.0),
        specularity=(0.6, 1.0), compliance=(0.0, 0.1), friction=(0.15, 0.45),
    ),
    "plastic": _type(
        "insulating", (0.25, 0.45, 0.7), macro_freq=(0.2, 0.8), macro_amp=(0.0, 0.3),
        micro_freq=(0.4, 0.9), micro_amp=(0.0, 0.3), regularity=(0.5, 1.0),
        specularity=(0.35, 0.7), compliance=(0.15, 0.45), friction=(0.2, 0.5),
    ),
    "stone": _type(
        "medium", (0.5, 0.5, 0.47), macro_freq=(0.0, 0.6), macro_amp=(0.4, 0.9),
        micro_freq=(0.2, 0.8), micro_amp=(0.4, 0.9), regularity=(0.0, 0.3),
        specularity=(0.05, 0.3), compliance=(0.0, 0.1), friction=(0.4, 0.8),
    ),
    "rubber": _type(
        "insulating", (0.18, 0.18, 0.2), macro_freq=(0.2, 0.8), macro_amp=(0.0, 0.4),
        micro_freq=(0.3, 0.8), micro_amp=(0.05, 0.35), regularity=(0.3, 0.9),
        specularity=(0.15, 0.45), compliance=(0.55, 0.95), friction=(0.7, 1.0),
    ),
    "paper": _type(
        "insulating", (0.85, 0.83, 0.78), macro_freq=(0.3, 0.9), macro_amp=(0.0, 0.2),
        micro_freq=(0.5, 1.0), micro_amp=(0.1, 0.4), regularity=(0.1, 0.5),
        specularity=(0.0, 0.1), compliance=(0.2, 0.4), friction=(0.35, 0.6),
    ),
    "ceramic": _type(
        "medium", (0.8, 0.78, 0.72), macro_freq=(0.2, 0.7), macro_amp=(0.0, 0.3),
        micro_freq=(0.6, 1.0), micro_amp=(0.0, 0.2), regularity=(0.6, 1.0),
        specularity=(0.5, 0.9), compliance=(0.0, 0.08), friction=(0.1, 0.4),
    ),
    # held out of training by default: mixes of the others' traits
    "cork": _type(
        "insulating", (0.62, 0.48, 0.32), macro_freq=(0.4, 0.9), macro_amp=(0.1, 0.4),
        micro_freq=(0.1, 0.5), micro_amp=(0.5, 0.9), regularity=(0.0, 0.3),
        specularity=(0.0, 0.1), compliance=(0.4, 0.7), friction=(0.5, 0.8),
    ),
    "leather": _type(
        "insulating", (0.4, 0.25, 0.15), macro_freq=(0.5, 1.0), macro_amp=(0.1, 0.35),
        micro_freq=(0.4, 0.8), micro_amp=(0.2, 0.5), regularity=(0.1, 0.5),
        specularity=(0.25, 0.55), compliance=(0.35, 0.65), friction=(0.5, 0.85),
    ),
}  # fmt: skip
HELDOUT_TYPES = ("cork", "leather")
TRAINING_TYPES = tuple(t for t in MATERIAL_TYPES if t not in HELDOUT_TYPES)


#: how a material's colour is drawn (``data.colour``): ``by_type`` from its own type's colour (the
#: type, and with it compliance and the thermal class, can be read off the colour);
#: ``independent`` from the colour of a type drawn uniformly among all :data:`MATERIAL_TYPES`,
#: whatever the material's type: colour then varies within a type as widely as between types,
#: and the type shows only through texture, relief and specularity (seed 002's photographs);
#: or ``grey``: every material the one neutral :data:`GREY`, so that colour carries neither the
#: type nor noise a model could memorise, and only the relief's shading is left to read
ColourMode = Literal["by_type", "independent", "grey"]
COLOUR_MODES: tuple[str, ...] = get_args(ColourMode)
#: the base colour of every material under ``data.colour: grey`` (jittered as any base colour)
GREY = (0.55, 0.55, 0.55)
#: the base colours a material may wear, by name: each type's own, and ``grey``
PALETTES: dict[str, tuple[float, float, float]] = {
    **{name: t.colour for name, t in MATERIAL_TYPES.items()},
    "grey": GREY,
}


def palette_type(kind: str, colour: ColourMode, key: tuple[int, ...]) -> str:
    """The type whose colour a material of type ``kind`` wears under ``colour`` mode
    (:data:`COLOUR_MODES`): ``kind`` itself, or a type drawn from the generator seeded by ``key``
    (its own, so that the material's other parameters are the ``by_type`` material's)."""
    if colour == "by_type":
        return kind
    if colour == "grey":
        return "grey"
    if colour != "independent":
        raise ValueError(f"unknown colour mode {colour!r}; the modes are {list(COLOUR_MODES)}")
    names = sorted(MATERIAL_TYPES)
    return names[int(np.random.default_rng(key).integers(len(names)))]


def draw_material(kind: str, rng: np.random.Generator, palette: str | None = None) -> Material:
    """A material of type ``kind``: each parameter uniform within the type's range, ``thermal``
    the class level ± 0.1, the colour that of ``palette`` in :data:`PALETTES` (default: ``kind``; ``"grey"``:
    :data:`GREY`) times a brightness of 0.85-1.15 plus ± 0.03 a channel."""
    palette = palette or kind
    for name, known in ((kind, MATERIAL_TYPES), (palette, PALETTES)):
        if name not in known:
            raise ValueError(f"unknown material type {name!r}; the types are {list(known)}")
    t = MATERIAL_TYPES[kind]
    values = {name: float(rng.uniform(*t.ranges[name])) for name in sorted(t.ranges)}
    values["thermal"] = float(np.clip(THERMAL_CLASSES[t.thermal] + rng.uniform(-0.1, 0.1), 0, 1))
    values["orientation"] = float(rng.uniform())
    base = PALETTES[palette]
    shade = rng.uniform(0.85, 1.15) * np.asarray(base) + rng.uniform(-0.03, 0.03, 3)
    colour = np.clip(shade, 0, 1)
    values.update(red=float(colour[0]), green=float(colour[1]), blue=float(colour[2]))
    return Material(**values)


# -- the surface ---------------------------------------------------------------------------------


def band_noise(size: int, cycles: float, rng: np.random.Generator, width: float = 0.35):
    """Periodic noise ``(size, size)`` of unit standard deviation whose spectrum is a ring at
    ``cycles`` cycles across the patch (relative width ``width``)."""
    f = np.fft.fftfreq(size) * size
    radius = np.hypot(f[:, None], f[None, :])
    ring = np.exp(-0.5 * ((radius - cycles) / (width * cycles + 0.5)) ** 2)
    spectrum = ring * (rng.normal(size=(size, size)) + 1j * rng.normal(size=(size, size)))
    noise = np.fft.ifft2(spectrum).real
    return noise / (noise.std() + 1e-12)


def height_field(material: Material, size: int, rng: np.random.Generator) -> np.ndarray:
    """The surface's relief ``(size, size)`` over the unit patch (periodic), in patch units:
    a macro texture (a grating at ``macro_freq`` blended by ``regularity`` with noise of the
    same frequency), plus a micro texture of noise at ``micro_freq``."""
    m = material
    macro_cycles = round(2 + 8 * m.macro_freq)
    micro_cycles = 14 + 26 * m.micro_freq
    y, x = np.meshgrid(np.arange(size) / size, np.arange(size) / size, indexing="ij")
    # integer wave numbers along x and y, so that the grating is periodic on the patch
    angle = np.pi * m.orientation
    kx, ky = round(macro_cycles * np.cos(angle)), round(macro_cycles * np.sin(angle))
    grating = np.sqrt(2) * np.sin(2 * np.pi * (kx * x + ky * y) + rng.uniform(0, 2 * np.pi))
    macro = m.regularity * grating + (1 - m.regularity) * band_noise(size, macro_cycles, rng)
    micro = band_noise(size, micro_cycles, rng)
    return 0.02 * m.macro_amp * macro + 0.0025 * (0.1 + m.micro_amp) * micro


def render_view(
    material: Material,
    height: np.ndarray,
    roll: float,
    image_size: int,
    pigment: np.ndarray | None = None,
) -> np.ndarray:
    """The material photographed from a camera rolled by ``roll`` degrees about the surface's
    x axis, under a diffuse light from above: ``(3, S, S)`` uint8.

    The camera sees a 0.7 × 0.7 / cos(roll) window of the patch (foreshortened along y), so a
    steeper view sees more of the surface. Shading: albedo × (0.35 ambient + 0.65 Lambert of the
    light straight above) + a Blinn-Phong highlight towards the camera whose strength and
    sharpness grow with ``specularity``. ``pigment`` (the micro texture's noise, unit std)
    varies the albedo by ±12 %.
    """
    if not -89 < roll < 89:
        raise ValueError(f"roll must lie within (-89, 89) degrees, got {roll}")
    n = height.shape[0]
    gy, gx = np.gradient(np.pad(height, 1, mode="wrap"), 1 / n)
    gx, gy = gx[1:-1, 1:-1], gy[1:-1, 1:-1]
    theta = np.radians(roll)
    u = (np.arange(image_size) + 0.5) / image_size - 0.5
    rows, cols = np.meshgrid(0.5 + 0.7 * u / np.cos(theta), 0.5 + 0.7 * u, indexing="ij")
    where = np.stack([rows * n, cols * n])
    sample = lambda a: map_coordinates(a, where, order=1, mode="grid-wrap")  # noqa: E731
    normal = np.stack([-sample(gx), -sample(gy), np.ones((image_size, image_size))])
    normal /= np.linalg.norm(normal, axis=0, keepdims=True)
    light = np.array([0.0, 0.0, 1.0])
    view = np.array([0.0, -np.sin(theta), np.cos(theta)])
    half = (light + view) / np.linalg.norm(light + view)
    lambert = np.clip(np.tensordot(light, normal, 1), 0, 1)
    spec = np.clip(np.tensordot(half, normal, 1), 0, 1) ** (8 + 120 * material.specularity)
    albedo = np.asarray([material.red, material.green, material.blue])[:, None, None]
    if pigment is not None:
        albedo = albedo * (1 + 0.12 * np.clip(sample(pigment), -2.5, 2.5))[None]
    image = albedo * (0.35 + 0.65 * lambert)[None] + 0.5 * material.specularity * spec[None]
    return (np.clip(image, 0, 1) * 255 + 0.5).astype(np.uint8)


def measure_properties(
    material: Material, rng: np.random.Generator, noise: float = 2.0
) -> np.ndarray:
    """The 15 properties at :data:`LOCATIONS` (5) locations, ``(5, 15)`` float32 in 0-100.

    Each location jitters every latent parameter (std 0.03, twice that on an irregular surface:
    ``0.03 (2 - regularity)``), applies :data:`PROPERTY_FORMULAS`, and adds Gaussian
    measurement noise of std ``noise`` (property units); values are clipped to 0-100.
    """
    base = {name: getattr(material, name) for name in LATENT_NAMES}
    jitter = 0.03 * (2 - material.regularity)
    local = {k: np.clip(v + rng.normal(0, jitter, LOCATIONS), 0, 1) for k, v in base.items()}
    values = np.stack([PROPERTY_FORMULAS[p](local) for p in PROPERTY_NAMES], axis=1) * 100
    values = values + rng.normal(0, noise, values.shape)
    return np.clip(values, 0, 100).astype(np.float32)


def material_sample(
    kind: str,
    rng: np.random.Generator,
    view_angles: Sequence[float],
    image_size: int,
    noise: float = 2.0,
    palette: str | None = None,
) -> dict[str, np.ndarray]:
    """One material of type ``kind`` (coloured as type ``palette``, default ``kind``):
    ``images (V, 3, S, S)`` uint8 at ``view_angles``, ``properties (5, 15)`` float32 and
    ``latents (13,)`` float32 (:data:`LATENT_NAMES`)."""
    material = draw_material(kind, rng, palette)
    surface = 4 * image_size  # the patch's resolution: finer than any view samples it
    height = height_field(material, surface, rng)
    pigment = band_noise(surface, 14 + 26 * material.micro_freq, rng)
    images = np.stack([render_view(material, height, a, image_size, pigment) for a in view_angles])
    return {
        "images": images,
        "properties": measure_properties(material, rng, noise),
        "latents": material.array(),
    }


def material_job(
    job: tuple[int, int, int, str, tuple[float, ...], int, float, str],
) -> dict[str, np.ndarray]:
    """A preparation worker's job: ``(seed, pool, index, type, view_angles, image_size,
    noise, colour)`` -> :func:`material_sample` of material ``index`` of ``pool``, its random
    numbers from ``(seed, pool, index)``, its colour by ``colour`` mode (:func:`palette_type`,
    from ``(seed, pool, index, 1)``)."""
    seed, pool, index, kind, view_angles, image_size, noise, colour = job
    rng = np.random.default_rng((seed, pool, index))
    palette = palette_type(kind, colour, (seed, pool, index, 1))
    return material_sample(kind, rng, view_angles, image_size, noise, palette)
