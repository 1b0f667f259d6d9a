"""The predictor methods by name: :func:`make_predictor` looks a method up in :data:`REGISTRY` and builds it from
its own typed settings.

=========  ================================================================  ==================================
method     what it is                                                        settings
=========  ================================================================  ==================================
adaptive   the paper's method extended with spin: a spin EKF, the maps'      :class:`AdaptiveSettings`
           parameters adapted, a spin-aware bounce (SpinPredictor)
paper      the seed paper's method: its per-axis Kalman filter, parameters   :class:`PaperSettings`
           adapted through the maps (ModelPredictor, adaptive)
fixed      the paper's filter and closed forms with the model's fixed        :class:`PaperSettings`
           parameters (ModelPredictor, not adaptive)
poly       the paper's baseline [14]: polynomial fit, discrete model         :class:`PolySettings`
physics    an EKF on drag + Magnus, RK4 prediction (PhysicsPredictor)        :class:`PhysicsSettings`
learned    a neural network from the last frames (LearnedPredictor)          :class:`LearnedSettings`
=========  ================================================================  ==================================
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .compat import REMOVED_IN, warn_renamed
from .interface import DEFAULT_HIT_PLANE_X, TrajectoryPredictor

if TYPE_CHECKING:
    from .filters.kalman import FilterConfig
    from .filters.spin import SpinFilterConfig
    from .methods.paper import AdaptConfig
    from .methods.poly import PolyConfig


@dataclass(frozen=True)
class PaperSettings:
    """Settings of the methods ``paper`` and ``fixed`` (:class:`predictor.methods.paper.ModelPredictor`).

    filter: the per-axis filter's settings, a :class:`predictor.filters.kalman.FilterConfig`, a dict of its
    fields, a name of :data:`predictor.filters.kalman.FILTER_PRESETS`, or None (``FilterConfig()``); adapt: the
    adaptation's iterations, an :class:`predictor.methods.paper.AdaptConfig` or a dict of its fields, None for
    the defaults; min_frames: frames before the first prediction (>= 3); compiled: run the frame compiled with
    numba (:class:`predictor.methods.compiled.CompiledModelPredictor`, the same predictions to rounding), False:
    the plain-Python reference (``PINGPONG_COMPILED=0`` turns it off for every predictor built).
    """

    filter: FilterConfig | dict[str, Any] | str | None = None
    adapt: AdaptConfig | dict[str, Any] | None = None
    min_frames: int = 5
    compiled: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.compiled, bool):
            raise ValueError(f"the paper predictor's setting compiled must be True or False, got {self.compiled!r}")


@dataclass(frozen=True)
class AdaptiveSettings:
    """Settings of the method ``adaptive`` (:class:`predictor.methods.adaptive.SpinPredictor`).

    filter: the spin filter's settings, a :class:`predictor.filters.spin.SpinFilterConfig`, a dict of its fields
    (over the model's own settings), or None / "default" (the model's own); branch: carry the corkscrew decision
    not taken at the bounce on as a second filter (False: the filter's decision alone); min_frames: frames before
    the first prediction (>= 3); compiled: run the per-frame work compiled with numba
    (:class:`predictor.methods.compiled.CompiledSpinPredictor`, the same predictions to rounding), False: the
    plain-Python reference (:class:`predictor.methods.adaptive.SpinPredictor`); the environment variable
    ``PINGPONG_COMPILED=0`` turns it off for every predictor built.
    """

    filter: SpinFilterConfig | dict[str, Any] | str | None = None
    branch: bool = True
    min_frames: int = 5
    compiled: bool = True

    def __post_init__(self) -> None:
        for name in ("branch", "compiled"):
            v = getattr(self, name)
            if not isinstance(v, bool):
                raise ValueError(f"the adaptive predictor's setting {name} must be True or False, got {v!r}")


@dataclass(frozen=True)
class PolySettings:
    """Settings of the method ``poly`` (:class:`predictor.methods.poly.PolyPredictor`).

    poly: a :class:`predictor.methods.poly.PolyConfig` or a dict of its fields, None for the defaults;
    min_frames: frames before the first prediction (at least 4 are used).
    """

    poly: PolyConfig | dict[str, Any] | None = None
    min_frames: int = 5


@dataclass(frozen=True)
class PhysicsSettings:
    """Settings of the method ``physics`` (:class:`predictor.methods.physics.PhysicsPredictor`).

    filter: the filter's settings, a :class:`predictor.filters.spin.SpinFilterConfig`, a dict of its fields, or
    None / "default" (``SpinFilterConfig()``); min_frames: frames before the first prediction (>= 3).
    """

    filter: SpinFilterConfig | dict[str, Any] | str | None = None
    min_frames: int = 5


@dataclass(frozen=True)
class LearnedSettings:
    """Settings of the method ``learned`` (:class:`predictor.methods.learned.LearnedPredictor`): min_frames, the
    frames before the first prediction (>= 3)."""

    min_frames: int = 5


@dataclass(frozen=True)
class Method:
    """A registered predictor method: its name, its settings dataclass and its builder
    ``build(hit_plane_x, model, settings) -> TrajectoryPredictor``."""

    name: str
    settings: type
    build: Callable[[float, Any, Any], TrajectoryPredictor]

    @property
    def setting_names(self) -> tuple[str, ...]:
        """The names of this method's settings (the fields of its settings dataclass)."""
        return tuple(f.name for f in fields(self.settings))


#: The methods by name, in the order :data:`METHODS` lists them.
REGISTRY: dict[str, Method] = {}


def register(name: str, settings: type) -> Callable[[Callable[..., TrajectoryPredictor]], Callable[..., Any]]:
    """Decorator: register ``build(hit_plane_x, model, settings)`` as the method ``name`` with its settings class."""

    def deco(build: Callable[..., TrajectoryPredictor]) -> Callable[..., TrajectoryPredictor]:
        REGISTRY[name] = Method(name, settings, build)
        return build

    return deco


def all_setting_names() -> tuple[str, ...]:
    """Every setting some method takes, sorted."""
    return tuple(sorted({n for m in REGISTRY.values() for n in m.setting_names}))


# -- model arguments -----------------------------------------------------------------------------------------------
def load_predictor_model(model: Any) -> Any:
    """The :class:`predictor.model.PredictorModel` of a ``model`` argument: a model file (str or Path;
    FileNotFoundError if missing, ValueError if not a model file), a loaded PredictorModel, or None (the packaged
    default); TypeError for anything else."""
    from .model import PredictorModel, load_model

    if isinstance(model, PredictorModel):
        return model
    if model is None or isinstance(model, (str, Path)):
        return load_model(model)  # FileNotFoundError for a missing file, ValueError naming the problem otherwise
    raise TypeError(
        f"model must be a model file path (str or pathlib.Path), a predictor.model.PredictorModel "
        f"or None (the packaged default), got {type(model).__name__}"
    )


def _config(value: Any, cls: type) -> Any:
    """A config dataclass from a settings value: the instance itself, a dict of its fields, or None."""
    return cls(**value) if isinstance(value, dict) else value


def filter_config(value: Any) -> Any:
    """The per-axis filter's :class:`~predictor.filters.kalman.FilterConfig` from a ``filter`` setting (a config,
    a dict of its fields, a preset name, or None); ValueError for an unknown preset name."""
    from .filters.kalman import FILTER_PRESETS, FilterConfig

    if isinstance(value, str):
        if value not in FILTER_PRESETS:
            raise ValueError(f"unknown filter preset {value!r}; accepted: {', '.join(FILTER_PRESETS)}")
        return FILTER_PRESETS[value]
    return _config(value, FilterConfig)


def spin_filter_config(value: Any, model: Any = None) -> Any:
    """The spin filter's :class:`~predictor.filters.spin.SpinFilterConfig` from a ``filter`` setting (None /
    "default": the model's own settings, or the defaults without a model; a dict: over those; a config as it is)."""
    from .filters.spin import SpinFilterConfig

    base = model.spin_filter_settings() if model is not None else {}
    if value is None or value == "default":
        return SpinFilterConfig(**base)
    if isinstance(value, dict):
        return SpinFilterConfig(**{**base, **value})
    if isinstance(value, SpinFilterConfig):
        return value
    raise ValueError(
        f"filter for the spin-aware predictors must be a SpinFilterConfig, a dict of its fields or "
        f"'default', got {value!r}"
    )


def is_per_axis_filter(value: Any) -> bool:
    """True if a ``filter`` setting names the paper's per-axis filter (a FilterConfig, a preset name other than
    "default", or a dict with a field the spin filter does not have), not the spin filter."""
    from .filters.kalman import FilterConfig
    from .filters.spin import SpinFilterConfig

    return (
        isinstance(value, FilterConfig)
        or (isinstance(value, str) and value != "default")
        or (isinstance(value, dict) and not set(value) <= set(SpinFilterConfig.__dataclass_fields__))
    )


def _no_maps_warning(stacklevel: int) -> None:
    warnings.warn(
        "the packaged default model has no trained maps yet: running with fixed parameters",
        RuntimeWarning,
        stacklevel=stacklevel + 1,
    )


def compiled_allowed() -> bool:
    """False when the environment variable ``PINGPONG_COMPILED`` is "0" (every predictor then runs its
    plain-Python reference, whatever its ``compiled`` setting)."""
    return os.environ.get("PINGPONG_COMPILED", "1").strip() != "0"


# -- the methods ------------------------------------------------------------------------------------------------
def _model_predictor(hit_plane_x: float, model: Any, s: PaperSettings, adaptive: bool) -> TrajectoryPredictor:
    from .methods.paper import AdaptConfig, ModelPredictor
    from .model import stack_maps

    m = load_predictor_model(model)
    if adaptive and not m.adaptive and model is None:
        _no_maps_warning(4)
        adaptive = False
    cls = ModelPredictor
    if s.compiled and compiled_allowed() and (not adaptive or (m.maps is not None and stack_maps(m.maps) is not None)):
        from .methods.compiled import CompiledModelPredictor as cls
    return cls(
        m, adaptive, hit_plane_x, filter_config(s.filter), _config(s.adapt, AdaptConfig), min_frames=s.min_frames
    )


@register("adaptive", AdaptiveSettings)
def build_adaptive(hit_plane_x: float, model: Any, s: AdaptiveSettings) -> TrajectoryPredictor:
    """The spin-aware SpinPredictor; a model without a spin model (file version 1) runs the paper's predictor,
    and the packaged model without maps the fixed parameters, each with a RuntimeWarning."""
    from .methods.adaptive import SpinPredictor
    from .methods.paper import AdaptConfig, ModelPredictor
    from .model import stack_maps

    m = load_predictor_model(model)
    adaptive = True
    if not m.adaptive and model is None:
        _no_maps_warning(3)
        adaptive = False
    if adaptive and m.has_spin_model:
        cls = SpinPredictor
        if s.compiled and compiled_allowed() and m.maps is not None and stack_maps(m.maps) is not None:
            from .methods.compiled import CompiledSpinPredictor as cls
        return cls(m, True, hit_plane_x, spin_filter_config(s.filter, m), min_frames=s.min_frames, branch=s.branch)
    if adaptive:
        warnings.warn(
            f"the predictor model (file version {m.file_version}) records no spin model (meta 'spin', "
            "written by `pingpong fit-predictor` since version 2): the adaptive predictor runs without "
            "spin adaptation; refit the model to adapt the spin",
            RuntimeWarning,
            stacklevel=3,
        )
    return ModelPredictor(m, adaptive, hit_plane_x, filter_config(s.filter), AdaptConfig(), min_frames=s.min_frames)


@register("paper", PaperSettings)
def build_paper(hit_plane_x: float, model: Any, s: PaperSettings) -> TrajectoryPredictor:
    """The paper's ModelPredictor, adaptive (the packaged model without maps: fixed, with a RuntimeWarning)."""
    return _model_predictor(hit_plane_x, model, s, True)


@register("fixed", PaperSettings)
def build_fixed(hit_plane_x: float, model: Any, s: PaperSettings) -> TrajectoryPredictor:
    """The paper's ModelPredictor with the model's fixed parameters."""
    return _model_predictor(hit_plane_x, model, s, False)


@register("poly", PolySettings)
def build_poly(hit_plane_x: float, model: Any, s: PolySettings) -> TrajectoryPredictor:
    """The baseline [14] with the model's polynomial-model constants."""
    from .methods.poly import PolyConfig, PolyPredictor

    return PolyPredictor(load_predictor_model(model), hit_plane_x, _config(s.poly, PolyConfig), min_frames=s.min_frames)


@register("physics", PhysicsSettings)
def build_physics(hit_plane_x: float, model: Any, s: PhysicsSettings) -> TrajectoryPredictor:
    """The physics baseline; it takes no model (``model`` is ignored)."""
    from .methods.physics import PhysicsPredictor

    return PhysicsPredictor(hit_plane_x, spin_filter_config(s.filter), min_frames=s.min_frames)


@register("learned", LearnedSettings)
def build_learned(hit_plane_x: float, model: Any, s: LearnedSettings) -> TrajectoryPredictor:
    """The learned predictor; ``model`` a learned model file, a LearnedModel, or None (the packaged one)."""
    from .methods.learned import LearnedModel, LearnedPredictor, load_learned

    if isinstance(model, LearnedModel):
        lm = model
    elif model is None or isinstance(model, (str, Path)):
        lm = load_learned(model)
    else:
        raise TypeError(
            f"model for the learned predictor must be a learned model file (str or pathlib.Path, "
            f"from `pingpong train-learned`), a predictor.methods.learned.LearnedModel or None (the packaged "
            f"default), got {type(model).__name__}"
        )
    return LearnedPredictor(lm, hit_plane_x, min_frames=s.min_frames)


#: The method names :func:`make_predictor` accepts.
METHODS: tuple[str, ...] = tuple(REGISTRY)


def make_predictor(
    method: str = "adaptive",
    hit_plane_x: float = DEFAULT_HIT_PLANE_X,
    model: str | Path | Any | None = None,
    **settings: Any,
) -> TrajectoryPredictor:
    """Build the predictor ``method`` (one of :data:`METHODS`, see the module docstring) for the hit plane
    x = ``hit_plane_x`` [m] in (0, 4].

    model: for every method but ``learned`` and ``physics`` a model file (str or Path; FileNotFoundError if
    missing, ValueError if it is not a model file), a loaded :class:`predictor.model.PredictorModel`, or None for
    the packaged default (TypeError for anything else); for ``learned`` a learned model file or a
    :class:`predictor.methods.learned.LearnedModel`, None for the packaged ``models/learned.npz``; ``physics``
    takes none. settings: the method's settings by keyword (the fields of its settings dataclass,
    :data:`REGISTRY` [method].settings). ValueError for an unknown method or a setting no method takes, listing the
    accepted names; a setting of another method only is ignored with a FutureWarning (an error from 0.3.0).

    Deprecated (until 0.3.0): ``make_predictor("adaptive", filter=<a FilterConfig, a preset name other than
    "default", or a dict of FilterConfig fields>)`` runs the paper's per-axis filter: it is
    ``make_predictor("paper", filter=...)``, with a FutureWarning.
    """
    if method not in REGISTRY:
        raise ValueError(f"unknown predictor method {method!r}; accepted: {', '.join(METHODS)}")
    if method == "adaptive" and is_per_axis_filter(settings.get("filter")):
        filter_config(settings["filter"])  # an unknown preset name is an error before the warning
        warn_renamed(
            "predictor call",
            'make_predictor("adaptive", filter=<a per-axis FilterConfig or preset>)',
            'make_predictor("paper", ...)',
        )
        method = "paper"
    entry = REGISTRY[method]
    names = entry.setting_names
    unknown = sorted(set(settings) - set(all_setting_names()))
    if unknown:
        raise ValueError(f"unknown predictor settings {unknown} for method {method!r}; accepted: {', '.join(names)}")
    other = sorted(k for k, v in settings.items() if k not in names and v is not None)
    if other:
        warnings.warn(
            f"predictor settings {other} are not settings of method {method!r} (accepted: {', '.join(names)}) and "
            f"are ignored; from {REMOVED_IN} they are an error",
            FutureWarning,
            stacklevel=2,
        )
    s = entry.settings(**{k: v for k, v in settings.items() if k in names and v is not None})
    return entry.build(hit_plane_x, model, s)


def warm_up_compiled(methods: tuple[str, ...] = ("adaptive", "paper", "fixed")) -> None:
    """Compile (or load from the numba cache) the kernels of the compiled ``methods``: each built with the
    packaged model and fed 8 frames of a served ball."""
    for method in methods:
        p = make_predictor(method, compiled=True)
        for i in range(8):
            p.update(i / 120.0, (-1.5 + 0.05 * i, 0.1, 0.3 - 0.002 * i))
            p.predict()
