"""Starting points for the planner: region tours, their perturbations, hovering.

Gradient methods on the smooth robustness stop at the first local optimum; with
disjunctions (``or``, either-or missions) a bad start stays on the wrong side.
The starts here are feasible waypoint sets (projected onto the kinematic and
workspace constraints by a small QP):

- **tour** ``i``: every UAV visits, in the order of their time windows, the
  regions it must be ``in`` (atoms under an even number of negations); at every
  disjunction the ``i``-th operand is chosen, so each branch of an either-or
  mission gets its own start. UAVs sharing a region aim at distinct points of a
  lattice inside it (identical positions would leave a separation atom with a
  zero gradient). Each flight between targets follows a collision-free route
  (:mod:`.routes`) around the regions the spec says to avoid (:func:`keep_outs`:
  ``in`` atoms under an odd number of negations, and ``x/y/z`` bounds that must
  hold throughout); a region avoided on the left of an ``until`` is free once
  the UAV has visited the right operand's region;
- **tour** ``i`` **route** ``r``: the same targets along the ``r``-th route of
  another homotopy class (around the other side of an obstacle), where one exists;
- **random** ``i``: a tour with seeded Gaussian noise on every waypoint, its
  standard deviation a fraction of each axis' own workspace extent;
- **hover**: every UAV stays at its start.

The projection onto the kinematic limits keeps a routed tour out of its avoid
regions: at dense instants along the route, the spline's position must stay on
the route's side of each nearby box (one linear inequality per instant and box,
the face the route is farthest outside of). When the limits cannot follow the
route in time, the tour is projected without these rows (the optimizer then
starts from a tour that may cut an obstacle).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from drake_codesign.planning.constraints import AxisConstraints, add_waypoint_constraints
from drake_codesign.planning.minjerk import build_trajectory_map
from drake_codesign.planning.routes import KeepOut, RouteMap, routes
from drake_codesign.planning.shapes import MIN_JERK, SegmentShape
from drake_codesign.stl.exact import BoxLike
from drake_codesign.stl.formula import (
    Always,
    And,
    Compare,
    Eventually,
    Formula,
    Implies,
    In,
    Not,
    Or,
    Until,
)

#: Fraction of the velocity limit a tour cruises at.
CRUISE_FRACTION = 0.8

#: Slower cruises tried, as fractions of the velocity limit, when the limits cannot
#: follow a routed tour's corridor at :data:`CRUISE_FRACTION`.
SLOWER_CRUISE_FRACTIONS = (0.4, 0.2)

#: Cost per metre of violation of a soft corridor row (the squared distance to the
#: desired tour costs 1 per m^2).
SOFT_CORRIDOR_WEIGHT = 100.0

#: Largest spacing (s) of the instants at which a routed tour is kept out of its avoid regions.
CORRIDOR_SPACING = 0.025

#: Boxes farther than this (m) from the route at an instant get no row there.
CORRIDOR_REACH = 0.5

#: Largest margin (m) by which the projected tour keeps out of an avoid region.
CORRIDOR_MARGIN = 0.05


@dataclass(frozen=True)
class Target:
    """A region a UAV must be in at some time of a window.

    Attributes:
        drone: UAV name.  region: region name.
        earliest, latest: the window in which the atom is read, s from t = 0.
        hold: how long it must stay once there (the ``always`` windows between the
            atom and the nearest enclosing ``eventually``), s.
    """

    drone: str
    region: str
    earliest: float
    latest: float
    hold: float = 0.0


@dataclass(frozen=True)
class Avoid:
    """A box a UAV must stay out of, from the spec.

    Attributes:
        drone: UAV name.  box: the keep-out box (may be unbounded on some axes), m.
        released_by: regions whose visit ends the obligation (the right operand of
            the ``until`` whose left operand it is); empty: for the whole mission.
    """

    drone: str
    box: KeepOut
    released_by: frozenset[str] = frozenset()


def keep_outs(phi: Formula, regions: Mapping[str, BoxLike]) -> list[Avoid]:
    """The boxes the spec says to avoid: ``in`` atoms under an odd number of negations,
    and position bounds (``uav.z <= 1.5``) under ``always`` or on the left of ``until``."""
    found: list[Avoid] = []

    def walk(node: Formula, positive: bool, invariant: bool, release: frozenset[str]) -> None:
        if isinstance(node, In):
            if not positive:
                box = regions[node.region]
                found.append(
                    Avoid(
                        node.drone, KeepOut(np.asarray(box.lower), np.asarray(box.upper)), release
                    )
                )
        elif isinstance(node, Compare):
            if invariant and node.signal in ("x", "y", "z"):
                axis = "xyz".index(node.signal)
                at_least = (node.op in (">=", ">")) == positive  # the bound that must hold
                lower, upper = np.full(3, -np.inf), np.full(3, np.inf)
                if at_least:
                    upper[axis] = node.c
                else:
                    lower[axis] = node.c
                found.append(Avoid(node.drone, KeepOut(lower, upper), release))
        elif isinstance(node, Not):
            walk(node.phi, not positive, invariant, release)
        elif isinstance(node, Implies):
            walk(node.left, not positive, invariant, release)
            walk(node.right, positive, invariant, release)
        elif isinstance(node, And | Or):
            for operand in node.operands:
                walk(operand, positive, invariant, release)
        elif isinstance(node, Always):
            walk(node.phi, positive, True, release)
        elif isinstance(node, Eventually):
            walk(node.phi, positive, False, release)
        elif isinstance(node, Until):
            goals = frozenset(t.region for t in targets(node.right, 0))
            walk(node.left, positive, True, release | goals)
            walk(node.right, positive, False, release)

    walk(phi, True, False, frozenset())
    return found


@dataclass(frozen=True)
class Start:
    """A named starting point: ``waypoints`` (n_drones, K, 3) are the free ``p_1 .. p_K``, m."""

    name: str
    waypoints: np.ndarray


def choice_count(phi: Formula, positive: bool = True) -> int:
    """Largest number of operands of a choice (``or``, or ``and`` under a negation) in ``phi``."""
    if isinstance(phi, Not):
        return choice_count(phi.phi, not positive)
    if isinstance(phi, Implies):
        return max(2, choice_count(phi.left, not positive), choice_count(phi.right, positive))
    own = len(phi.operands) if isinstance(phi, Or if positive else And) else 1
    return max([own] + [choice_count(child, positive) for child in phi.children()])


def targets(phi: Formula, choice: int) -> list[Target]:
    """The regions the UAVs must visit when every choice takes operand ``choice`` (mod arity)."""
    found: list[Target] = []

    def walk(node: Formula, lo: float, hi: float, positive: bool, hold: float) -> None:
        if isinstance(node, In):
            if positive:
                found.append(Target(node.drone, node.region, lo, hi, hold))
        elif isinstance(node, Not):
            walk(node.phi, lo, hi, not positive, hold)
        elif isinstance(node, Implies):  # l -> r  ==  (not l) or r
            if positive and choice % 2 == 0:
                walk(node.right, lo, hi, True, hold)
            elif positive:
                walk(node.left, lo, hi, False, hold)
            else:
                walk(node.left, lo, hi, True, hold)
                walk(node.right, lo, hi, False, hold)
        elif isinstance(node, And | Or):
            chooses = isinstance(node, Or) == positive
            operands = (node.operands[choice % len(node.operands)],) if chooses else node.operands
            for operand in operands:
                walk(operand, lo, hi, positive, hold)
        elif isinstance(node, Always):
            walk(node.phi, lo + node.a, hi + node.b, positive, hold + node.b - node.a)
        elif isinstance(node, Eventually):
            walk(node.phi, lo + node.a, hi + node.b, positive, 0.0)
        elif isinstance(node, Until):
            walk(node.right, lo + node.a, hi + node.b, positive, 0.0)
            walk(node.left, lo, hi + node.b, positive, node.b)

    walk(phi, 0.0, 0.0, True, 0.0)
    return found


def lattice_points(lower: np.ndarray, upper: np.ndarray, count: int) -> np.ndarray:
    """``count`` distinct points (count, 3) of a cubic lattice filling the box, m.

    One point is the centre; more take the first ``count`` nodes of an ``m x m x m``
    lattice, ``m = ceil(count^(1/3))``, spanning 90 % of each side (wide spacing
    for separation, a little room to the walls).
    """
    m = math.ceil(count ** (1.0 / 3.0) - 1e-9)
    steps = np.array([0.5]) if m == 1 else 0.05 + 0.9 * np.arange(m) / (m - 1)
    grid = np.stack(np.meshgrid(steps, steps, steps, indexing="ij"), axis=-1).reshape(-1, 3)
    return lower + grid[:count] * (upper - lower)


def aim_points(
    chosen: Sequence[Target], drone_names: Sequence[str], regions: Mapping[str, BoxLike]
) -> dict[tuple[str, str], np.ndarray]:
    """The point (3,) each (drone, region) pair of ``chosen`` aims at, m."""
    points = {}
    for region, box in regions.items():
        visitors = [
            d for d in drone_names if any(t.drone == d and t.region == region for t in chosen)
        ]
        if visitors:
            lattice = lattice_points(np.asarray(box.lower), np.asarray(box.upper), len(visitors))
            points.update({(d, region): p for d, p in zip(visitors, lattice, strict=True)})
    return points


#: A router: (from (3,), to (3,), regions visited so far) -> polyline (n, 3) from..to, and
#: the keep-out boxes in force on the way.
Router = Callable[[np.ndarray, np.ndarray, frozenset[str]], tuple[np.ndarray, list[KeepOut]]]


def _straight(a: np.ndarray, b: np.ndarray, visited: frozenset[str]):
    return np.vstack([a, b]), []


@dataclass(frozen=True)
class TourKnots:
    """A tour as a piecewise-linear path: ``times`` (m,) s, ``points`` (m, 3) m, and the
    keep-out boxes in force on each piece ``[times[i], times[i + 1]]`` (m - 1 lists)."""

    times: np.ndarray
    points: np.ndarray
    keep_out: tuple[tuple[KeepOut, ...], ...]

    def at(self, t: np.ndarray) -> np.ndarray:
        """Positions (len(t), 3) on the path at the times ``t``, m (held after the end)."""
        return np.stack([np.interp(t, self.times, self.points[:, a]) for a in range(3)], axis=1)

    def boxes_at(self, t: float) -> tuple[KeepOut, ...]:
        """The keep-out boxes in force at time ``t``."""
        if len(self.keep_out) == 0:
            return ()
        piece = int(
            np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.keep_out) - 1)
        )
        return self.keep_out[piece]


def tour_knots(
    start: np.ndarray,
    targets_in_order: Sequence[tuple[Target, np.ndarray]],
    cruise_speed: float,
    dwell: float,
    router: Router = _straight,
) -> TourKnots:
    """The path of a UAV touring its targets' aim points (see :func:`tour_positions`)."""
    start = np.asarray(start, dtype=float)
    knot_times, knots, pieces = [0.0], [start], []
    now, here, visited = 0.0, start, frozenset()

    def fly(to: np.ndarray, earliest: float) -> float:
        path, boxes = router(here, to, visited)
        steps = np.abs(np.diff(path, axis=0)).max(axis=1)
        total = float(steps.sum())
        arrive = max(earliest, now + total / cruise_speed + dwell)
        fractions = np.cumsum(steps)[:-1] / total if total > 0 else np.zeros(len(path) - 2)
        for fraction, point in zip(fractions, path[1:-1], strict=True):
            knot_times.append(now + fraction * (arrive - now))
            knots.append(point)
            pieces.append(tuple(boxes))
        knot_times.append(arrive)
        knots.append(to)
        pieces.append(tuple(boxes))
        return arrive

    for target, point in sorted(targets_in_order, key=lambda t: (t[0].earliest, t[0].latest)):
        arrive = fly(point, target.earliest)
        leave = arrive + max(dwell, target.hold)
        knot_times.append(leave)
        knots.append(point)
        visited = visited | {target.region}
        pieces.append(tuple(router(point, point, visited)[1]))
        now, here = leave, point
    if len(knots) > 1:
        fly(start, 0.0)
    return TourKnots(np.array(knot_times), np.array(knots), tuple(pieces))


def tour_positions(
    start: np.ndarray,
    targets_in_order: Sequence[tuple[Target, np.ndarray]],
    waypoint_times: np.ndarray,
    cruise_speed: float,
    dwell: float,
    router: Router = _straight,
) -> np.ndarray:
    """Positions (len(waypoint_times), 3) of a UAV touring its targets' aim points.

    Args:
        start: (3,) start position, m.
        targets_in_order: (target, aim point (3,)) pairs of one UAV.
        waypoint_times: (K,) times of the waypoints, s.
        cruise_speed: inf-norm speed of the flights, m/s.
        dwell: time spent at each target, s.
        router: the path of each flight (default: straight).

    The UAV flies (along the router's path) to each target in the order of the
    windows, arriving no earlier than the window opens, and stays
    ``max(dwell, target.hold)`` seconds before leaving for the next; after the
    last it flies back to its start (freeing shared regions for UAVs that arrive
    later).
    """
    knots = tour_knots(start, targets_in_order, cruise_speed, dwell, router)
    return knots.at(np.asarray(waypoint_times, dtype=float))


@dataclass(frozen=True)
class Corridor:
    """Linear rows keeping one UAV's spline on its route's side of the avoid boxes.

    Row ``i``: ``sign[i] * p_axis[i](times[i]) >= bound[i]`` (m), for UAV ``drone``.
    """

    drone: int
    times: np.ndarray
    axis: np.ndarray
    sign: np.ndarray
    bound: np.ndarray


def corridor(drone: int, knots: TourKnots, times: np.ndarray) -> Corridor:
    """The rows of :class:`Corridor` for a tour: at each instant of ``times`` (s) and each
    keep-out box in force within :data:`CORRIDOR_REACH` of the path, the face the path is
    farthest outside of, with a margin of half that distance up to :data:`CORRIDOR_MARGIN`."""
    times = np.asarray(times, dtype=float)
    points = knots.at(times)
    pieces = np.clip(
        np.searchsorted(knots.times, times, side="right") - 1, 0, max(0, len(knots.keep_out) - 1)
    )
    parts = []
    for piece in np.unique(pieces) if knots.keep_out else []:
        mine = pieces == piece
        for box in knots.keep_out[piece]:
            offsets = np.concatenate([box.lower - points[mine], points[mine] - box.upper], axis=1)
            face = np.argmax(offsets, axis=1)
            gap = offsets[np.arange(face.size), face]
            keep = (gap > 0.0) & (gap <= CORRIDOR_REACH)
            face, gap = face[keep], gap[keep]
            axis = face % 3
            margin = np.minimum(CORRIDOR_MARGIN, gap / 2)
            below = face < 3  # p <= lower - margin, as -p >= margin - lower
            sign = np.where(below, -1.0, 1.0)
            bound = np.where(below, margin - box.lower[axis], box.upper[axis] + margin)
            parts.append(np.stack([times[mine][keep], axis, sign, bound], axis=1))
    table = np.concatenate(parts) if parts else np.zeros((0, 4))
    return Corridor(drone, table[:, 0], table[:, 1].astype(int), table[:, 2], table[:, 3])


def _add_corridor(
    prog: MathematicalProgram,
    variables: np.ndarray,
    rows: Corridor,
    n_segments: int,
    segment_duration: float,
    start_position: np.ndarray,
    start_velocity: np.ndarray,
    slack_weight: float | None = None,
    shape: SegmentShape = MIN_JERK,
) -> None:
    """Adds the rows of one UAV's corridor (``variables`` (K, 3) its free waypoints, splines
    of the family ``shape``); with ``slack_weight`` (per m) as soft rows whose violations
    cost that much each."""
    if rows.times.size == 0:
        return
    position = build_trajectory_map(n_segments, segment_duration, rows.times, shape).position
    for axis in range(3):
        mine = rows.axis == axis
        if not np.any(mine):
            continue
        matrix = position[mine]
        fixed = matrix[:, 0] * start_position[axis] + matrix[:, -1] * start_velocity[axis]
        sign = rows.sign[mine]
        count = int(mine.sum())
        lhs, columns = sign[:, None] * matrix[:, 1:-1], variables[:, axis]
        if slack_weight is not None:
            slack = prog.NewContinuousVariables(count, "slack")
            prog.AddBoundingBoxConstraint(0.0, np.inf, slack)
            prog.AddLinearCost(np.full(count, slack_weight), 0.0, slack)
            lhs, columns = np.hstack([lhs, np.eye(count)]), np.concatenate([columns, slack])
        prog.AddLinearConstraint(
            lhs, rows.bound[mine] - sign * fixed, np.full(count, np.inf), columns
        )


def project(
    desired: np.ndarray,
    rows: AxisConstraints,
    start_positions: np.ndarray,
    start_velocities: np.ndarray,
    workspace_lower: np.ndarray,
    workspace_upper: np.ndarray,
    corridors: Sequence[Corridor] = (),
    segment_duration: float = 1.0,
    soft: bool = False,
    shape: SegmentShape = MIN_JERK,
) -> np.ndarray:
    """The feasible waypoints closest (least squares) to ``desired`` (n_drones, K, 3), m.

    With ``corridors`` (segments of ``segment_duration`` s, splines of the family
    ``shape``) their rows hold too; with ``soft`` as closely as the limits allow
    (violations cost :data:`SOFT_CORRIDOR_WEIGHT`).

    Raises:
        ValueError: the kinematic and workspace constraints (and the corridors) admit
            no waypoints.
    """
    prog = MathematicalProgram()
    variables = prog.NewContinuousVariables(desired.size, "p").reshape(desired.shape)
    add_waypoint_constraints(
        prog, variables, rows, start_positions, start_velocities, workspace_lower, workspace_upper
    )
    for c in corridors:
        _add_corridor(
            prog,
            variables[c.drone],
            c,
            desired.shape[1],
            segment_duration,
            start_positions[c.drone],
            start_velocities[c.drone],
            SOFT_CORRIDOR_WEIGHT if soft else None,
            shape,
        )
    prog.AddQuadraticErrorCost(np.eye(desired.size), desired.ravel(), variables.ravel())
    result = ClarabelSolver().Solve(prog)
    if not result.is_success():
        what = "and the avoid corridors " if corridors else ""
        raise ValueError(
            f"no waypoints meet the kinematic limits {what}inside the workspace "
            f"({result.get_solution_result()})"
        )
    return result.GetSolution(variables.ravel()).reshape(desired.shape)


def _routed_projection(
    desired: np.ndarray,
    corridors: list[Corridor],
    slower: Callable[[float], tuple[np.ndarray, list[Corridor]]],
    constraint_args: tuple,
    segment_duration: float,
    score: Callable[[np.ndarray], float] | None,
    shape: SegmentShape = MIN_JERK,
) -> np.ndarray:
    """The start of a routed tour: its projection inside the corridors; when the limits
    cannot follow them at the tour's cruise, the best (``score``) projection of a slower
    tour inside its corridors; when none exists, the tour with soft corridor rows."""
    if not corridors:
        return project(desired, *constraint_args)
    try:
        return project(desired, *constraint_args, corridors, segment_duration, shape=shape)
    except ValueError:
        pass
    candidates = []
    for fraction in SLOWER_CRUISE_FRACTIONS:
        slow, slow_corridors = slower(fraction)
        try:
            candidates.append(
                project(slow, *constraint_args, slow_corridors, segment_duration, shape=shape)
            )
        except ValueError:
            continue
        if score is None:
            return candidates[0]
    if candidates:
        return max(candidates, key=score) if score is not None else candidates[0]
    return project(desired, *constraint_args, corridors, segment_duration, soft=True, shape=shape)


class TourRouter:
    """Routes of one UAV's flights around the boxes it must avoid (:mod:`.routes`).

    Args:
        route_map: the workspace's grid graph (shared by all UAVs).
        avoid: the UAV's :class:`Avoid` boxes.
        variant: which of the routes of a flight to take (0 the shortest; a flight
            with fewer takes its last).
        count: how many routes per flight to look for.
    """

    def __init__(self, route_map: RouteMap, avoid: Sequence[Avoid], variant: int, count: int):
        self._map, self._avoid = route_map, list(avoid)
        self._variant, self._count = variant, count
        self.alternatives = 0  # most routes any flight had, minus one
        self.blocked = False  # some flight found no route (it then flies straight)

    def boxes(self, visited: frozenset[str]) -> list[KeepOut]:
        """The boxes in force once the regions ``visited`` are visited."""
        return [a.box for a in self._avoid if not (a.released_by & visited)]

    def __call__(self, a: np.ndarray, b: np.ndarray, visited: frozenset[str]):
        boxes = self.boxes(visited)
        if np.array_equal(a, b):
            return np.vstack([a, b]), boxes
        found = routes(self._map, a, b, boxes, self._count)
        if not found:
            self.blocked = True
            return np.vstack([a, b]), []
        self.alternatives = max(self.alternatives, len(found) - 1)
        return found[min(self._variant, len(found) - 1)].points, boxes


def starting_points(
    phi: Formula,
    drone_names: Sequence[str],
    regions: Mapping[str, BoxLike],
    start_positions: np.ndarray,
    start_velocities: np.ndarray,
    waypoint_times: np.ndarray,
    rows: AxisConstraints,
    workspace_lower: np.ndarray,
    workspace_upper: np.ndarray,
    velocity_limit: float,
    segment_duration: float,
    n_random: int,
    rng: np.random.Generator,
    noise: np.ndarray | float,
    routes_per_tour: int = 2,
    corridor_times: np.ndarray | None = None,
    score: Callable[[np.ndarray], float] | None = None,
    shape: SegmentShape = MIN_JERK,
) -> list[Start]:
    """Feasible starts: routed tours per disjunct choice and route, ``n_random`` noisy
    tours, hover.

    Args:
        phi: the specification.
        drone_names: UAV names in array order.
        regions: region name -> box (``lower``, ``upper``), m.
        start_positions, start_velocities: (n_drones, 3) ``p_0`` (m), ``v_0`` (m/s).
        waypoint_times: (K,) times of ``p_1 .. p_K``, s.
        rows: kinematic rows of one axis.
        workspace_lower, workspace_upper: (3,) waypoint bounds, m.
        velocity_limit: vmax, m/s.  segment_duration: T, s.
        n_random: number of perturbed tours.
        rng: the seeded generator for the perturbations.
        noise: standard deviation of the perturbation, m: per axis (3,) or one number.
        routes_per_tour: routes of distinct homotopy classes tried per tour (>= 1).
        corridor_times: instants (s) at which routed tours are kept out of their
            avoid boxes; None: every :data:`CORRIDOR_SPACING` s over the waypoints' span.
        score: how good free waypoints (n_drones, K, 3) are (e.g. their exact
            robustness), to choose between projections of a routed tour whose
            corridor the limits cannot follow; None: the first that exists.
        shape: the spline family of the waypoints (the corridors hold on its splines).
    """
    constraint_args = (rows, start_positions, start_velocities, workspace_lower, workspace_upper)
    if corridor_times is None:
        span = float(waypoint_times[-1])
        corridor_times = np.linspace(0.0, span, int(math.ceil(span / CORRIDOR_SPACING)) + 1)
    avoid = keep_outs(phi, regions)
    route_map = RouteMap(workspace_lower, workspace_upper) if avoid else None

    def tour(choice: int, variant: int, cruise: float) -> tuple[np.ndarray, list[Corridor], int]:
        """Desired waypoints (n_drones, K, 3), corridors, and the most alternatives a flight had."""
        chosen = targets(phi, choice)
        points = aim_points(chosen, drone_names, regions)
        desired, corridors, more = [], [], 0
        for d, name in enumerate(drone_names):
            router: Router = _straight
            if route_map is not None:
                mine = [a for a in avoid if a.drone == name]
                router = TourRouter(route_map, mine, variant, routes_per_tour)
            visits = [(t, points[(name, t.region)]) for t in chosen if t.drone == name]
            knots = tour_knots(
                start_positions[d], visits, cruise * velocity_limit, segment_duration, router
            )
            desired.append(knots.at(waypoint_times))
            c = corridor(d, knots, corridor_times)
            if c.times.size:
                corridors.append(c)
            if isinstance(router, TourRouter):
                more = max(more, router.alternatives)
        return np.stack(desired), corridors, more

    starts, plain = [], []
    pending = [(choice, 0) for choice in range(choice_count(phi))]
    while pending:
        choice, variant = pending.pop(0)
        desired, corridors, more = tour(choice, variant, CRUISE_FRACTION)
        if variant == 0:
            plain.append(desired)
            pending += [(choice, v) for v in range(1, min(more, routes_per_tour - 1) + 1)]
        waypoints = _routed_projection(
            desired,
            corridors,
            lambda fraction, c=choice, v=variant: tour(c, v, fraction)[:2],
            constraint_args,
            segment_duration,
            score,
            shape,
        )

        name = f"tour {choice}" if variant == 0 else f"tour {choice} route {variant}"
        starts.append(Start(name, waypoints))
    for i in range(n_random):
        noisy = plain[i % len(plain)] + rng.normal(size=plain[0].shape) * noise
        starts.append(Start(f"random {i}", project(noisy, *constraint_args)))
    hover = np.repeat(start_positions[:, None, :], waypoint_times.size, axis=1)
    starts.append(Start("hover", project(hover, *constraint_args)))
    return starts
