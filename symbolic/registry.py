"""One map from a model's identity to its model object: every integrator and study asks here.

A model is named by a `ModelKey`: its kind (``full_g``, ``full_piecewise``, ``averaged``,
``averaged_const``), the **averaging order** N of the Lie series (the averaged model only; not
the Taylor integrator's order, which is chosen from the tolerance) and whether the averaged
model carries the series' gravity-gradient terms, and to which eps order K their slow-rate
corrections go (`adiabatic`; 0: the frozen-orbit normal form). The key is also what the
runtime's caches of generated sources are indexed by, so a cached integrator is found without
building its model.
"""

from __future__ import annotations

from dataclasses import dataclass

from .names import AVERAGED_STATE_NAMES, FULL_STATE_NAMES, RESONANT_EXTRA_STATES
from .series_numeric import check_eps_order

FULL_KINDS = ("full_g", "full_piecewise")
AVERAGED_KINDS = ("averaged", "averaged_const")
KINDS = FULL_KINDS + AVERAGED_KINDS
# the names a user gives the models (the CLI's --model, the API's model=): each is one kind,
# mapped here and nowhere else
USER_NAMES = {"full": "full_g", "piecewise": "full_piecewise", "averaged": "averaged"}


def kind_of(user_name: str) -> str:
    """The kind of a user's model name (`USER_NAMES`)."""
    if user_name not in USER_NAMES:
        raise ValueError(f"model {user_name!r}: allowed {', '.join(USER_NAMES)}")
    return USER_NAMES[user_name]


def user_name_of(kind: str) -> str:
    """The user's name of a kind (the inverse of `kind_of`)."""
    return {k: n for n, k in USER_NAMES.items()}[kind]


@dataclass(frozen=True)
class ModelKey:
    kind: str
    averaging_order: int | None = None
    gg: bool = False
    eps_order: int = 0
    resonance: tuple[int, int] | None = None  # the averaged gg model's kept k:m term

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown model {self.kind!r}: allowed {', '.join(KINDS)}")
        if self.kind == "averaged":
            n = self.averaging_order
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise ValueError(f"the averaged model needs an averaging order >= 1, not {n!r}")
            check_eps_order(self.eps_order, self.gg)
            if self.resonance is not None:
                from .resonant_model import check_resonance

                if not self.gg:
                    raise ValueError(
                        "a resonant averaged model needs the gravity-gradient "
                        "terms, through which the orbit forces the attitude"
                    )
                pair = check_resonance(tuple(self.resonance))
                object.__setattr__(self, "resonance", pair)
        elif self.averaging_order is not None or self.gg or self.eps_order or self.resonance:
            # only the averaged model depends on them: one key per model object
            object.__setattr__(self, "resonance", None)
            object.__setattr__(self, "averaging_order", None)
            object.__setattr__(self, "gg", False)
            object.__setattr__(self, "eps_order", 0)

    @property
    def full(self) -> bool:
        """The full models: attitude states, fast time t; the averaged ones: slow time tau."""
        return self.kind in FULL_KINDS

    @property
    def state_names(self) -> tuple[str, ...]:
        if self.full:
            return FULL_STATE_NAMES
        return AVERAGED_STATE_NAMES + (RESONANT_EXTRA_STATES if self.resonance else ())


def model_key(
    kind: str,
    averaging_order: int | None = None,
    gg: bool = False,
    eps_order: int = 0,
    resonance: tuple[int, int] | None = None,
) -> ModelKey:
    return ModelKey(kind, averaging_order, bool(gg), eps_order, resonance)


def model_object(key: ModelKey):
    """The `model.OdeModel` of a key (each built once per process; the derivations behind
    them are cached on disk, see `derived_cache`)."""
    if key.kind in FULL_KINDS:
        from . import model

        return model.MODELS[key.kind]()
    if key.kind == "averaged":
        if key.resonance is not None:
            from .resonant_model import resonant_model

            return resonant_model(key.averaging_order, key.eps_order, key.resonance)
        from .averaged_model import averaged_model

        return averaged_model(key.averaging_order, gg=key.gg, eps_order=key.eps_order)
    from .baseline_model import constant_area_model

    return constant_area_model()
