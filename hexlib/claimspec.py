"""The claims as data: one typed spec per claim of ``data/claims.toml``, its rule as thresholds, and
the study arms it reads.

A claim's frozen text (``[claims.NAME]``) and its machine-readable rule (``[decisions.NAME]``) are
read once into a :class:`ClaimSpec`; the verdict of a row comes from :meth:`Rule.verdict` and nothing
else. Study labels are built by :func:`arm_label` from an :class:`Arm` of :data:`ARMS` and never parsed
back: tables carry the configuration columns (``algorithm``, ``n_robots``, ``w_group``, ...) for that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["Arm", "ARMS", "arm_label", "Rule", "ClaimSpec", "claim_specs", "VERDICTS", "amendment2_rule"]

#: every verdict word a row can carry
VERDICTS = ("reproduced", "not reproduced", "contradicted", "not shown", "equivalent", "inconclusive", "reported")
_CONTRADICTED = ("ci_below_0", "ci_above_high", "estimate_above_0")
_OTHERWISE = ("not reproduced", "not shown", "inconclusive")


# ------------------------------------------------------------------------------------------- arms
@dataclass(frozen=True)
class Arm:
    """One optimiser arm of the claims' studies: an algorithm, an optional variant name and the
    configuration keys (of :func:`hexlib.studies.study_config`) that make the variant."""

    algorithm: str
    variant: str = ""
    config: dict = field(default_factory=dict, hash=False, compare=False)

    @property
    def name(self) -> str:
        return f"{self.algorithm}[{self.variant}]" if self.variant else self.algorithm

    @property
    def display(self) -> str:
        """The arm as the verdict texts write it (``CPSO[random]``)."""
        return self.algorithm.upper() + (f"[{self.variant}]" if self.variant else "")


_ARM_LIST = (
    Arm("pso"), Arm("cpso"), Arm("sa"), Arm("individual"), Arm("population"), Arm("random"), Arm("bayes"),
    Arm("pso", "scalar rand", {"rand": "scalar"}), Arm("sa", "uniform", {"proposal": "uniform"}),
    # the controls of cpso_sensing_helps and the exploratory CPSO variants
    Arm("cpso", "random", {"grouping": "random"}), Arm("cpso", "one group", {"grouping": "swarm"}),
    Arm("cpso", "speed", {"sensing": "speed"}), Arm("cpso", "hidden", {"sensing": "hidden"}),
    # readings of the clustering and of rand(1)
    Arm("cpso", "split, no packing", {"pack": False}), Arm("cpso", "join", {"cluster_method": "join"}),
    Arm("cpso", "zscore", {"normalize": "zscore"}), Arm("cpso", "rank", {"normalize": "rank"}),
    Arm("cpso", "scalar rand", {"rand": "scalar"}),
)
#: the arms by name (``"cpso[random]"``)
ARMS = {a.name: a for a in _ARM_LIST}


def arm_label(arm: Arm | str, at=None, tag: str = "") -> str:
    """The study label of ``arm`` at ``at`` (a swarm size, ``"w=0.8"``, ``"d0.5"``; None: no ``@``
    part) with ``tag`` appended: the one place labels are made."""
    name = arm.name if isinstance(arm, Arm) else ARMS[arm].name if arm in ARMS else _unknown_arm(arm)
    return f"{name}@{at}{tag}" if at is not None else f"{name}{tag}"


def _unknown_arm(arm):
    raise ValueError(f"arm={arm!r}: valid arms are {sorted(ARMS)}")


# ------------------------------------------------------------------------------------------ rules
@dataclass(frozen=True)
class Rule:
    """A claim's decision rule (``[decisions.NAME]`` of data/claims.toml).

    The claim is reproduced when every condition set holds: ``test`` (the Holm-adjusted one-sided
    p-value below ``alpha``), the estimate in ``[low, high]`` (``(low, high]`` with ``low_open``), the
    second estimate ``close`` below ``close_below``. Otherwise, in this order: ``contradicted`` when its
    condition holds, ``equivalent`` when an equivalence margin is set and TOST rejects both sides,
    else ``otherwise``. ``code`` is the rule's short name (``"report"``: a reported row, no verdict).
    """

    code: str
    test: bool = False
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    close_below: float | None = None
    contradicted: str | None = None
    equivalence_margin_mm_s: float | None = None
    otherwise: str = "not reproduced"
    alpha: float = 0.05

    def __post_init__(self):
        if self.contradicted is not None and self.contradicted not in _CONTRADICTED:
            raise ValueError(f"contradicted={self.contradicted!r}: valid values are {list(_CONTRADICTED)} or absent")
        if self.otherwise not in _OTHERWISE:
            raise ValueError(f"otherwise={self.otherwise!r}: valid values are {list(_OTHERWISE)}")
        if self.contradicted == "ci_above_high" and self.high is None:
            raise ValueError("contradicted='ci_above_high' needs a high threshold")
        if not 0.0 < self.alpha < 1.0:
            raise ValueError(f"alpha={self.alpha!r}: expected a level in (0, 1)")

    @property
    def reports(self) -> bool:
        return self.code == "report"

    def decide_code(self, close: float | None = None) -> str:
        """The ``decide`` column of a judged row (the second estimate appended where the rule has one)."""
        if self.close_below is None:
            return self.code
        if close is None or not math.isfinite(close):
            raise ValueError(f"rule {self.code!r} needs the second estimate 'close'; got {close!r}")
        return f"{self.code}:{close:.4f}"

    def verdict(self, estimate: float, ci_lo: float = math.nan, ci_hi: float = math.nan, p_holm: float = math.nan,
                *, close: float | None = None, equivalent: bool | None = None) -> str:
        """The verdict word of one judged row (NaN p-values and bounds satisfy no condition)."""
        if self.reports:
            return "reported"
        ok = True
        if self.test:
            ok &= bool(p_holm < self.alpha)
        if self.low is not None:
            ok &= bool(self.low < estimate if self.low_open else self.low <= estimate)
        if self.high is not None:
            ok &= bool(estimate <= self.high)
        if self.close_below is not None:
            if close is None:
                raise ValueError(f"rule {self.code!r} needs the second estimate 'close'")
            ok &= bool(close < self.close_below)
        if ok:
            return "reproduced"
        if ((self.contradicted == "ci_below_0" and ci_hi < 0) or (self.contradicted == "ci_above_high" and ci_lo > self.high)
                or (self.contradicted == "estimate_above_0" and estimate > 0)):
            return "contradicted"
        if self.equivalence_margin_mm_s is not None:
            if equivalent is None:
                raise ValueError(f"rule {self.code!r} has an equivalence margin: pass equivalent= (the TOST outcome)")
            if equivalent:
                return "equivalent"
        return self.otherwise


_RULE_KEYS = {"code", "test", "low", "high", "low_open", "close_below", "contradicted", "otherwise"}
_SPEC_KEYS = {"title", "table", "statistic", "arms", "compares", "all_rows"} | _RULE_KEYS


# ------------------------------------------------------------------------------------------ specs
@dataclass(frozen=True)
class ClaimSpec:
    """One claim: its frozen text, the study block it reads, the arms it compares and its rule."""

    name: str
    title: str
    where: str
    paper: str
    role: str
    metric: str
    data: str
    rule_text: str
    table: str
    statistic: str
    rule: Rule
    arms: tuple[str, ...] = ()
    compares: tuple[tuple[str, str], ...] = ()
    all_rows: bool = False
    paper_value: float | None = None

    @property
    def confirmatory(self) -> bool:
        return self.role == "confirmatory"

    def pairs(self, at=None, tag: str = "") -> list[tuple[str, str]]:
        """The (a, b) labels the claim compares at ``at`` (see :func:`arm_label`)."""
        return [(arm_label(a, at, tag), arm_label(b, at, tag)) for a, b in self.compares]

    def labels(self, at=None, tag: str = "") -> list[str]:
        """The labels of the arms the claim reads at ``at``."""
        return [arm_label(a, at, tag) for a in self.arms]


def claim_specs(claims: dict) -> dict[str, ClaimSpec]:
    """The specs of a loaded claims file (:func:`hexlib.claims.load_claims`), in the file's order.

    Every claim needs a ``[decisions]`` entry and every entry a claim; unknown keys and arms are
    refused by name."""
    text, dec = claims.get("claims", {}), claims.get("decisions", {})
    alpha = float(claims.get("meta", {}).get("alpha", 0.05))
    if set(text) != set(dec):
        raise ValueError(f"data/claims.toml: claims without a [decisions] entry {sorted(set(text) - set(dec))}, "
                         f"decisions without a claim {sorted(set(dec) - set(text))}")
    out = {}
    for name, c in text.items():
        d = dec[name]
        unknown = set(d) - _SPEC_KEYS
        if unknown:
            raise ValueError(f"[decisions.{name}]: unknown keys {sorted(unknown)}; valid keys are {sorted(_SPEC_KEYS)}")
        for key in ("title", "table", "statistic", "code"):
            if key not in d:
                raise ValueError(f"[decisions.{name}] needs {key!r}")
        arms = tuple(d.get("arms", ()))
        compares = tuple(tuple(p) for p in d.get("compares", ()))
        if any(len(p) != 2 for p in compares):
            raise ValueError(f"[decisions.{name}] compares={d['compares']!r}: expected [a, b] pairs of arms")
        for a in arms + tuple(x for p in compares for x in p):
            if a not in ARMS:
                raise ValueError(f"[decisions.{name}]: arm {a!r} is not known; valid arms are {sorted(ARMS)}")
        rule = Rule(**{k: d[k] for k in _RULE_KEYS if k in d}, alpha=alpha)
        out[name] = ClaimSpec(name=name, title=d["title"], where=c["where"], paper=c["paper"], role=c["role"], metric=c["metric"],
                              data=c["data"], rule_text=c["rule"], table=d["table"], statistic=d["statistic"],
                              rule=rule, arms=arms, compares=compares, all_rows=bool(d.get("all_rows", False)),
                              paper_value=c.get("paper_value"))
    return out


def amendment2_rule(claims: dict) -> Rule:
    """Amendment 2's rule for the central claim (``[amendment_2] rule`` and ``precedence``): reproduced
    (Holm-adjusted one-sided p < alpha) > contradicted (95 % CI below 0) > equivalent (TOST at the
    margin) > inconclusive."""
    a2 = claims["amendment_2"]
    return Rule(code="amendment_2", test=True, contradicted="ci_below_0",
                equivalence_margin_mm_s=float(a2["equivalence_margin_mm_s"]), otherwise="inconclusive",
                alpha=float(claims.get("meta", {}).get("alpha", 0.05)))
