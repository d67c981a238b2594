"""Hierarchical clustering of robots with a maximum group size (CPSO, paper eq. 6).

Distance (eq. 6). Robots ``i`` and ``j`` are compared through their normalised speed
``v_n`` and normalised sensing feature ``p_n``::

    l_ij = sqrt( w_sp (v_n,i - v_n,j)^2 + w_ss (p_n,i - p_n,j)^2 )

which is the Euclidean distance between the scaled coordinates
``(sqrt(w_sp) v_n, sqrt(w_ss) p_n)``; these coordinates are fed to scikit-learn's
``AgglomerativeClustering`` (so every Euclidean linkage, Ward included, works on
eq. 6). A feature with ``k`` columns contributes ``w_ss * sum_c (dp_c)^2``.

Normalisation. Each column (speed and every feature column) is normalised across the
swarm *at clustering time*; default ``"minmax"`` maps it onto [0, 1] (a constant
column becomes 0; one fast outlier squeezes every other robot into a narrow band);
``"zscore"`` (zero mean, unit standard deviation), ``"rank"`` (average ranks mapped onto
[0, 1], robust to outliers) and ``"none"`` are options.

Number of clusters. By default (``n_clusters="auto"``) the tree is first cut into
``ceil(n / max_group)`` clusters, the fewest that could respect the size limit;
alternatively pass an integer ``n_clusters`` or a ``distance_threshold`` (sklearn's
meaning: merges at or above the threshold are undone).

Maximum group size, top-down enforcement. The full merge tree is built
(``compute_full_tree=True``) and read from ``children_``. Starting from the clusters
of the cut above, every cluster (tree node) holding more than ``max_group`` robots is
replaced by its two children, repeatedly, until every group fits. The result is the
set of largest subtrees of the cut's clusters with at most ``max_group`` members: a
valid cut of the same dendrogram, hence a partition of all robots that only refines
the unconstrained clustering (before packing, below). When ``max_group >= n`` nothing is split and the labels
are those of plain scikit-learn.

Packing (``pack=True``, default). A chain-shaped tree - tied or nearly tied measurements, a
coarse or binary sensor, a converged swarm - is split one robot at a time, so ``n`` tied robots
would give ``n - max_group`` singletons. After the split, the fragments of every split node are
therefore packed again: taken in the leaf order of the full tree (so neighbours in the tree stay
together), consecutive fragments are joined while the joined group holds at most ``max_group``
robots. With ``n_clusters="auto"`` the cut only serves to reach the fewest groups, so packing runs
over all fragments and may join neighbouring clusters of the cut (the result then no longer only
refines it); with an explicit ``n_clusters`` or ``distance_threshold`` the cut is kept and only
the fragments of each split cluster are packed.
``pack=False`` gives the plain split.

Literal reading (``method="join"``). Start from singletons and repeatedly join the closest pair
of robots or groups (distance of ``linkage``, Lance-Williams update), refusing any join that
would exceed ``max_group``, until no allowed join is left (ties: the lowest pair of indices).
``method="tree_split"`` (default) is the cut-and-split of the scikit-learn tree above.

Labels are canonical: groups are numbered 0, 1, ... in order of their lowest robot
index, so they do not depend on sklearn's internal numbering.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import check_choice, check_int, check_real

__all__ = ["cluster_with_max_group", "weighted_coordinates", "canonical_labels", "Clustering", "LINKAGES",
           "NORMALIZATIONS", "METHODS"]

LINKAGES = ("ward", "complete", "average", "single")
NORMALIZATIONS = ("minmax", "zscore", "rank", "none")
METHODS = ("tree_split", "join")


@dataclass(frozen=True)
class Clustering:
    """Details of one clustering.

    labels : (n,) canonical group labels.
    normalized : (n, 1 + k) normalised speed (column 0) and feature columns, unweighted.
    coordinates : (n, 1 + k) weighted coordinates (Euclidean distance = eq. 6).
    n_clusters_initial : number of clusters of the cut before the size constraint.
    children : (n - 1, 2) sklearn merge tree.
    """

    labels: np.ndarray
    normalized: np.ndarray
    coordinates: np.ndarray
    n_clusters_initial: int
    children: np.ndarray


def canonical_labels(labels) -> np.ndarray:
    """Renumber labels 0, 1, ... in order of first appearance."""
    labels = np.asarray(labels)
    _, first = np.unique(labels, return_index=True)
    order = np.argsort(first)
    mapping = {labels[first[o]]: new for new, o in enumerate(order)}
    return np.array([mapping[v] for v in labels], dtype=np.int64)


def _normalize(col, how):
    if how == "none":
        return col.astype(float)
    if how == "rank":
        from scipy.stats import rankdata

        r = rankdata(col)  # ties share their average rank
        return (r - 1.0) / (col.size - 1) if col.size > 1 and np.ptp(col) > 0 else np.zeros_like(col, dtype=float)
    if how == "minmax":
        span = col.max() - col.min()
        return (col - col.min()) / span if span > 0 else np.zeros_like(col, dtype=float)
    std = col.std()
    return (col - col.mean()) / std if std > 0 else np.zeros_like(col, dtype=float)


def _split_input(X):
    if isinstance(X, tuple):
        if len(X) != 2:
            raise ValueError("X as a tuple must be (speed, feature)")
        speed, feature = X
    else:
        arr = np.asarray(X, dtype=float)
        if arr.ndim == 1:
            speed, feature = arr, None
        elif arr.ndim == 2 and arr.shape[1] >= 1:
            speed, feature = arr[:, 0], (arr[:, 1:] if arr.shape[1] > 1 else None)
        else:
            raise ValueError(f"X must be (n,) speeds or (n, 1 + k) [speed, features]; got shape {arr.shape}")
    speed = np.asarray(speed, dtype=float)
    if speed.ndim != 1 or speed.size == 0:
        raise ValueError(f"speed must be a non-empty 1-D array; got shape {speed.shape}")
    if feature is not None:
        feature = np.asarray(feature, dtype=float)
        if feature.ndim == 1:
            feature = feature[:, None]
        if feature.ndim != 2 or feature.shape[0] != speed.shape[0]:
            raise ValueError(
                f"feature must have shape ({speed.shape[0]},) or ({speed.shape[0]}, k); got {feature.shape}"
            )
    data = speed if feature is None else np.column_stack([speed, feature])
    if not np.all(np.isfinite(data)):
        raise ValueError("speed and feature must be finite (no NaN/inf)")
    return speed, feature


def weighted_coordinates(X, w_speed=1.0, w_sensing=1.0, normalize="minmax"):
    """Return ``(normalized, coordinates)``; Euclidean distances of ``coordinates`` are eq. (6)."""
    w_speed = check_real(w_speed, "w_speed", low=0.0)
    w_sensing = check_real(w_sensing, "w_sensing", low=0.0)
    check_choice(normalize, "normalize", NORMALIZATIONS)
    speed, feature = _split_input(X)
    cols = [speed] if feature is None else [speed] + [feature[:, j] for j in range(feature.shape[1])]
    normalized = np.column_stack([_normalize(c, normalize) for c in cols])
    weights = np.array([w_speed] + [w_sensing] * (len(cols) - 1))
    if not np.any(weights > 0):
        raise ValueError(
            "at least one weight must be > 0: w_speed" + ("" if feature is None else " or w_sensing")
        )
    return normalized, normalized * np.sqrt(weights)


def cluster_with_max_group(
    X,
    w_speed=1.0,
    w_sensing=1.0,
    max_group=10,
    *,
    linkage="ward",
    n_clusters="auto",
    distance_threshold=None,
    normalize="minmax",
    method="tree_split",
    pack=True,
    return_details=False,
):
    """Cluster robots on (speed, feature) with eq. (6) and at most ``max_group`` per group.

    Parameters
    ----------
    X : (n,) or (n, 1 + k) array, or tuple (speed (n,), feature (n,) | (n, k))
        Column 0 is the speed, further columns the sensing feature(s).
    w_speed, w_sensing : float >= 0
        ``w_sp`` and ``w_ss`` of eq. (6).
    max_group : int >= 1
        Maximum number of robots in one group (Table I: 10).
    linkage : {"ward", "complete", "average", "single"}
        Linkage criterion of the agglomeration.
    n_clusters : "auto", int or None
        Clusters of the initial cut; ``"auto"`` = ``ceil(n / max_group)``. Must be
        None/"auto" when ``distance_threshold`` is given.
    distance_threshold : float or None
        Alternative cut (sklearn semantics).
    normalize : {"minmax", "zscore", "rank", "none"}
    method : {"tree_split", "join"}
        Cut-and-split of the full tree (default) or the literal greedy join (module docstring).
    pack : bool
        Re-pack the fragments of split nodes (``method="tree_split"`` only; module docstring).
    return_details : bool
        Return a :class:`Clustering` instead of the labels.

    Returns
    -------
    labels : (n,) int array (or :class:`Clustering`).
    """
    from sklearn.cluster import AgglomerativeClustering

    max_group = check_int(max_group, "max_group", low=1)
    check_choice(linkage, "linkage", LINKAGES)
    check_choice(method, "method", METHODS)
    if not isinstance(pack, (bool, np.bool_)):
        raise ValueError(f"pack must be True or False; got {pack!r}")
    normalized, coords = weighted_coordinates(X, w_speed, w_sensing, normalize)
    n = coords.shape[0]
    if method == "join":
        labels = canonical_labels(_greedy_join(coords, max_group, linkage))
        if return_details:
            return Clustering(labels, normalized, coords, int(labels.max()) + 1, np.empty((0, 2), dtype=np.int64))
        return labels
    auto_cut = False
    if distance_threshold is not None:
        distance_threshold = check_real(distance_threshold, "distance_threshold", low=0.0)
        if n_clusters not in (None, "auto"):
            raise ValueError("give either n_clusters or distance_threshold, not both")
        n_clusters = None
    elif n_clusters is None or n_clusters == "auto":
        n_clusters = max(1, math.ceil(n / max_group))
        auto_cut = True
    else:
        n_clusters = check_int(n_clusters, "n_clusters", low=1)
        n_clusters = min(n_clusters, n)

    if n == 1:
        labels = np.zeros(1, dtype=np.int64)
        out = Clustering(labels, normalized, coords, 1, np.empty((0, 2), dtype=np.int64))
        return out if return_details else labels

    model = AgglomerativeClustering(
        n_clusters=n_clusters,
        distance_threshold=distance_threshold,
        linkage=linkage,
        metric="euclidean",
        compute_full_tree=True,
    ).fit(coords)
    children = np.asarray(model.children_, dtype=np.int64)
    c0 = int(model.n_clusters_)

    # tree bookkeeping: node n + i is created by merge i from children[i]
    n_nodes = 2 * n - 1
    size = np.ones(n_nodes, dtype=np.int64)
    parent = np.full(n_nodes, -1, dtype=np.int64)
    for i, (a, b) in enumerate(children):
        size[n + i] = size[a] + size[b]
        parent[a] = parent[b] = n + i

    # initial cut = roots after the first n - c0 merges (identical to sklearn's cut)
    last = n + (n - c0)
    roots = [node for node in range(last) if parent[node] == -1 or parent[node] >= last]

    # top-down: split every node bigger than max_group into its two children
    fragments, stack = [], list(roots)
    while stack:
        node = stack.pop()
        if size[node] > max_group:
            stack.extend(children[node - n])
        else:
            fragments.append(node)
    if pack and auto_cut:
        # the cut was only a device for the fewest groups: pack over all fragments in the leaf order of
        # the full tree, so that consecutive ones are tree neighbours (a tie-split chain leaves
        # singletons both inside split nodes and as roots of the cut)
        position = np.empty(n, dtype=np.int64)
        position[_leaves(2 * n - 2, children, n, _node_means(coords, children, n))] = np.arange(n)
        fragments.sort(key=lambda node: position[_leaves(node, children, n)].min())
        groups = _pack(fragments, size, max_group)
    elif pack:
        # a cut the caller asked for is kept: pack only the fragments of each split root
        groups = []
        mean = _node_means(coords, children, n)
        for root in roots:
            leaves = set(_leaves(root, children, n).tolist())
            own = [f for f in fragments if int(_leaves(f, children, n)[0]) in leaves]
            if len(own) == 1:
                groups.append(own)
                continue
            position = {leaf: i for i, leaf in enumerate(_leaves(root, children, n, mean).tolist())}
            own.sort(key=lambda node: min(position[leaf] for leaf in _leaves(node, children, n).tolist()))
            groups.extend(_pack(own, size, max_group))
    else:
        groups = [[f] for f in fragments]
    raw = np.empty(n, dtype=np.int64)
    for gid, members in enumerate(groups):
        for node in members:
            raw[_leaves(node, children, n)] = gid
    labels = canonical_labels(raw)
    if max_group >= n and not np.array_equal(labels, canonical_labels(model.labels_)):
        raise RuntimeError("internal error: tree cut disagrees with scikit-learn labels")
    if return_details:
        return Clustering(labels, normalized, coords, c0, children)
    return labels


def _node_means(coords, children, n):
    """Mean coordinates of the leaves under every tree node (leaves first, then merge i as node n + i)."""
    total = np.zeros((2 * n - 1, coords.shape[1]))
    count = np.ones(2 * n - 1)
    total[:n] = coords
    for i, (a, b) in enumerate(children):
        total[n + i] = total[a] + total[b]
        count[n + i] = count[a] + count[b]
    return total / count[:, None]


def _leaves(node, children, n, mean=None):
    """Leaves under ``node``. With ``mean`` (:func:`_node_means`) in a canonical dendrogram order: at every
    merge the child whose leaves have the smaller mean coordinates (speed first) comes first, so the order
    depends on the data, not on the row order (scikit-learn's left/right is arbitrary)."""
    out, stack = [], [node]
    while stack:
        m = stack.pop()
        if m < n:
            out.append(m)
        else:
            first, second = children[m - n]
            if mean is not None and tuple(mean[first]) > tuple(mean[second]):
                first, second = second, first
            stack.extend((second, first))
    return np.array(out, dtype=np.int64)


def _pack(fragments, size, max_group):
    """Join consecutive fragments (leaf order) while the joined group holds <= max_group robots."""
    groups, current, filled = [], [], 0
    for node in fragments:
        if current and filled + size[node] > max_group:
            groups.append(current)
            current, filled = [], 0
        current.append(node)
        filled += int(size[node])
    if current:
        groups.append(current)
    return groups


def _greedy_join(coords, max_group, linkage):
    """Literal agglomeration: join the closest pair whose union has <= max_group robots, until none is left.

    Distances between groups follow ``linkage`` through the Lance-Williams update (Ward on squared
    Euclidean distances, so its joins are those of scikit-learn's Ward tree while no size limit bites).
    """
    from scipy.spatial.distance import pdist, squareform

    n = coords.shape[0]
    d = squareform(pdist(coords, "sqeuclidean" if linkage == "ward" else "euclidean"))
    np.fill_diagonal(d, np.inf)
    size = np.ones(n, dtype=np.int64)
    alive = np.ones(n, dtype=bool)
    label = np.arange(n)
    while True:
        allowed = alive[:, None] & alive[None, :] & (size[:, None] + size[None, :] <= max_group)
        masked = np.where(allowed, d, np.inf)
        flat = int(np.argmin(masked))  # first minimum in row-major order: lowest pair on ties
        i, j = divmod(flat, n)
        if not np.isfinite(masked[i, j]):
            break
        i, j = min(i, j), max(i, j)
        ni, nj, nk = size[i], size[j], size
        if linkage == "single":
            new = np.minimum(d[i], d[j])
        elif linkage == "complete":
            new = np.maximum(d[i], d[j])
        elif linkage == "average":
            new = (ni * d[i] + nj * d[j]) / (ni + nj)
        else:  # ward
            new = ((ni + nk) * d[i] + (nj + nk) * d[j] - nk * d[i, j]) / (ni + nj + nk)
        d[i, :] = new
        d[:, i] = new
        d[i, i] = np.inf
        d[j, :] = np.inf
        d[:, j] = np.inf
        size[i] += size[j]
        alive[j] = False
        label[label == j] = i
    return label
