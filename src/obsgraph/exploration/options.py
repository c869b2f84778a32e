"""The exploration option set (paper §3.3, DESIGN §6): which options retrieval activates, how
they are shown to the VLM, and how a choice becomes a navigation target.

**Activation** (:func:`build_option_set`), exactly the paper's rules:

* ``frontier`` — always (its options may be none, when no frontier is left);
* ``room_exploration`` — when retrieval returned rooms and the agent is in one of them: one
  option per unexplored cluster of that room (:mod:`~obsgraph.exploration.room_exploration`);
* ``view_refinement`` — when retrieval returned views: one option per retrieved view.

**Ids.** ``F<id>`` for a frontier (its tracker id, stable across steps), ``E<k>`` for a room
exploration cluster (numbered per step), and the view's own node id (``V12``) for a
refinement candidate, so that the view a VLM names in its refinement request is the option id.
The letters keep the kinds apart; lookups accept the ids as a model writes them (``" f3"``).

**What the VLM sees** (:class:`ExplorationOption`): a description in words (distances and
directions relative to the agent's heading, room names, object labels — never coordinates) and
images: a frontier's view; for a room cluster, the room's views with the clusters projected
onto them (retrieved views first, the room's other views only while some cluster is not shown
yet, at most ``max_room_views``) and the top-down map; for a refinement candidate, the view.

**Choice → target** (:func:`resolve_choice`), the only place a choice becomes coordinates:
frontier and room options carry targets computed when the options were built; a refinement
option needs the VLM's request (region description, strategy): the segmenter gives the region's
mask in the view and :func:`~obsgraph.exploration.refinement.refinement_target` the viewpoint.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, TypeGuard

import numpy as np
from numpy.typing import ArrayLike, NDArray

from obsgraph.core.actions import MoveTo
from obsgraph.core.checks import check_int
from obsgraph.core.errors import ConfigError, FormatError, NavigationError, NodeNotFound
from obsgraph.core.ids import Layer, NodeId
from obsgraph.core.observation import Observation
from obsgraph.core.segmentation import Segmenter
from obsgraph.core.vocabulary import EXPLORATION_KINDS, ExplorationKind, RefinementStrategy
from obsgraph.exploration.frontiers import Frontier
from obsgraph.exploration.occupancy import OccupancyGrid
from obsgraph.exploration.refinement import RefinementConfig, RefinementTarget, refinement_target
from obsgraph.exploration.room_exploration import (
    RoomExplorationConfig,
    RoomExplorationTarget,
    draw_room_exploration_map,
    geodesic_distance_field,
    project_targets_onto_view,
)

__all__ = [
    "EXPLORATION_KINDS",
    "ExplorationKind",
    "ExplorationOption",
    "NavigationTarget",
    "OptionSet",
    "OptionSetConfig",
    "RefinementRequestLike",
    "RoomContext",
    "ViewData",
    "build_option_set",
    "normalise_option_id",
    "resolve_choice",
]


#: The letter each option kind's id starts with.
_OPTION_LETTER: dict[str, str] = {"frontier": "F", "room_exploration": "E", "view_refinement": "V"}

#: Directions relative to the agent's heading, by 45° sector counter-clockwise from ahead.
_DIRECTIONS = ("ahead", "ahead-left", "left", "behind-left", "behind", "behind-right", "right", "ahead-right")


def normalise_option_id(text: str) -> str:
    """An option id as a model may write it (``" f3 "``) in canonical form (``"F3"``)."""
    if not isinstance(text, str):
        raise FormatError(f"an option id must be a string, got {text!r}")
    return text.strip().upper()


@dataclass(frozen=True, slots=True, eq=False)
class ViewData:
    """A stored view with the pixels and depth that options and refinement need.

    Attributes:
        view_id: its node id ``V<k>``.
        observation: the frame: rgb, depth, ``world_T_cam``, intrinsics and, with an oracle,
            instance ids.
        object_labels: labels of the objects the view shows (for the description).
    """

    view_id: NodeId
    observation: Observation
    object_labels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.view_id, NodeId) or self.view_id.layer is not Layer.VIEW:
            raise FormatError(f"ViewData.view_id must be a view id like V12, got {self.view_id!r}")
        if not isinstance(self.observation, Observation):
            raise FormatError(
                f"{self.view_id}: observation must be an Observation, got {type(self.observation).__name__}"
            )
        _check_labels(self.object_labels, f"{self.view_id}.object_labels")


@dataclass(frozen=True, slots=True, eq=False)
class RoomContext:
    """The room the agent is in, as room exploration needs it.

    Attributes:
        room_id: its node id ``R<k>``.
        name: readable name (``"kitchen"``, ``"bedroom 2"``).
        mask: ``(H, W)`` bool cells of the room on the occupancy grid. Read-only.
        targets: its unexplored clusters and their targets
            (:func:`~obsgraph.exploration.room_exploration.room_exploration_targets`).
        views: views connected to the room, in preference order (the room's views beyond the
            retrieved ones, for projecting the clusters).
        object_labels: labels of the objects assigned to the room.
    """

    room_id: NodeId
    name: str
    mask: NDArray[np.bool_]
    targets: tuple[RoomExplorationTarget, ...]
    views: tuple[ViewData, ...] = ()
    object_labels: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.room_id, NodeId) or self.room_id.layer is not Layer.ROOM:
            raise FormatError(f"RoomContext.room_id must be a room id like R3, got {self.room_id!r}")
        if not isinstance(self.name, str) or not self.name.strip():
            raise FormatError(f"{self.room_id}: name must be a non-empty string, got {self.name!r}")
        mask = np.array(self.mask)
        if mask.ndim != 2 or mask.dtype != np.bool_:
            raise FormatError(f"{self.room_id}: mask must be a 2-D bool array, got {mask.dtype} {mask.shape}")
        mask.setflags(write=False)
        object.__setattr__(self, "mask", mask)
        if not all(isinstance(t, RoomExplorationTarget) for t in self.targets):
            raise FormatError(f"{self.room_id}: targets must be RoomExplorationTarget records")
        object.__setattr__(self, "targets", tuple(self.targets))
        if not all(isinstance(v, ViewData) for v in self.views):
            raise FormatError(f"{self.room_id}: views must be ViewData records")
        object.__setattr__(self, "views", tuple(self.views))
        _check_labels(self.object_labels, f"{self.room_id}.object_labels")


@dataclass(frozen=True, slots=True)
class OptionSetConfig:
    """Settings of the option set.

    Attributes:
        max_room_views: most views a room's clusters are projected onto (the map comes on top).
        room_exploration: drawing settings of the room pictures.
        refinement: the refinement strategies' settings used by :func:`resolve_choice`.
    """

    max_room_views: int = 3
    room_exploration: RoomExplorationConfig = RoomExplorationConfig()
    refinement: RefinementConfig = RefinementConfig()

    def __post_init__(self) -> None:
        check_int("OptionSetConfig", "max_room_views", self.max_room_views, at_least=0)


@dataclass(frozen=True, slots=True, eq=False)
class ExplorationOption:
    """One place the agent could explore next, as the VLM is shown it.

    Attributes:
        option_id: ``F3``, ``E1`` or ``V12`` (module docstring, "Ids").
        kind: ``"frontier"``, ``"room_exploration"`` or ``"view_refinement"``.
        description: what it is, in words (no coordinates).
        images: ``(H, W, 3)`` uint8 pictures to show with it, in order (read-only).
        labels: object labels associated with it (in the room, in the view).
        target_xy: the precomputed navigable ``(x, y)`` in metres; None for a refinement
            candidate until the VLM has chosen a strategy.
        target_yaw: the heading to take there (radians); None with ``target_xy``.
        source_ids: the ids it was built from (the frontier; the room and the views its
            clusters were drawn on; the view).
        image_instance_ids: per image, its ``(H, W)`` instance ids when the frames carry them
            (the embedded simulator, for its visual oracle) or None; empty: none known.
    """

    option_id: str
    kind: ExplorationKind
    description: str
    images: tuple[NDArray[np.uint8], ...]
    labels: tuple[str, ...]
    target_xy: tuple[float, float] | None
    target_yaw: float | None
    source_ids: tuple[str, ...]
    image_instance_ids: tuple[NDArray[np.int32] | None, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in EXPLORATION_KINDS:
            raise FormatError(f"exploration option kind must be one of {EXPLORATION_KINDS}, got {self.kind!r}")
        letter = _OPTION_LETTER[self.kind]
        digits = self.option_id[1:] if isinstance(self.option_id, str) else ""
        if not (isinstance(self.option_id, str) and self.option_id[:1] == letter and digits.isdigit()):
            raise FormatError(f"the id of a {self.kind} option must look like {letter}3, got {self.option_id!r}")
        if not isinstance(self.description, str) or not self.description.strip():
            raise FormatError(f"option {self.option_id} needs a description")
        images = []
        for image in self.images:
            array = np.array(image)
            if array.ndim != 3 or array.shape[2] != 3 or array.dtype != np.uint8:
                raise FormatError(
                    f"images of option {self.option_id} must be uint8 (H, W, 3), got {array.dtype} {array.shape}"
                )
            array.setflags(write=False)
            images.append(array)
        object.__setattr__(self, "images", tuple(images))
        if self.image_instance_ids and len(self.image_instance_ids) != len(images):
            raise FormatError(
                f"option {self.option_id}: {len(self.image_instance_ids)} instance-id buffers for {len(images)} images"
            )
        for image, ids in zip(images, self.image_instance_ids):
            if ids is not None and np.shape(ids) != image.shape[:2]:
                raise FormatError(
                    f"option {self.option_id}: instance ids of shape {np.shape(ids)} for an image of {image.shape[:2]}"
                )
        _check_labels(self.labels, f"labels of option {self.option_id}")
        has_target = self.target_xy is not None
        if has_target != (self.target_yaw is not None) or has_target == (self.kind == "view_refinement"):
            raise FormatError(
                f"option {self.option_id}: frontier and room options carry a target (x, y and yaw), "
                "refinement options none"
            )
        if has_target:
            xy = np.asarray(self.target_xy, dtype=np.float64)
            yaw = self.target_yaw
            if xy.shape != (2,) or not np.all(np.isfinite(xy)) or not _is_number(yaw):
                raise FormatError(f"option {self.option_id}: target must be finite, got {self.target_xy}, {yaw}")
            object.__setattr__(self, "target_xy", (float(xy[0]), float(xy[1])))
            object.__setattr__(self, "target_yaw", float(yaw))
        if not isinstance(self.source_ids, tuple) or not all(isinstance(i, str) for i in self.source_ids):
            raise FormatError(f"option {self.option_id}: source_ids must be a tuple of ids")

    def __str__(self) -> str:
        return self.option_id

    @property
    def has_target(self) -> bool:
        """Whether the target is precomputed (frontier and room options)."""
        return self.target_xy is not None

    def get_target(self) -> tuple[float, float, float]:
        """The precomputed ``(x, y, yaw)``; raises :class:`FormatError` for a refinement candidate."""
        if self.target_xy is None or self.target_yaw is None:
            raise FormatError(f"option {self.option_id} has no precomputed target: a refinement needs its request")
        return self.target_xy[0], self.target_xy[1], self.target_yaw


@dataclass(frozen=True, slots=True, eq=False)
class OptionSet:
    """The options of one step and the kinds the retrieval activated.

    Attributes:
        options: frontiers, then room clusters, then refinement candidates (ids unique).
        activated_kinds: the kinds whose activation rule held (module docstring), in
            :data:`EXPLORATION_KINDS` order; a kind can be activated with no option.
        refinement_views: the views of the refinement options, in their order.
    """

    options: tuple[ExplorationOption, ...]
    activated_kinds: tuple[ExplorationKind, ...]
    refinement_views: tuple[ViewData, ...] = ()

    def __post_init__(self) -> None:
        ids = [o.option_id for o in self.options]
        repeated = sorted({i for i in ids if ids.count(i) > 1})
        if repeated:
            raise FormatError(f"option ids must be unique; repeated: {repeated}")
        inactive = sorted({o.kind for o in self.options} - set(self.activated_kinds))
        if inactive:
            raise FormatError(f"options of kinds that are not activated: {inactive}")
        refinement_ids = [o.option_id for o in self.options if o.kind == "view_refinement"]
        if [str(v.view_id) for v in self.refinement_views] != refinement_ids:
            raise FormatError("refinement_views must hold the views of the refinement options, in their order")

    @property
    def ids(self) -> tuple[str, ...]:
        """The option ids, in order."""
        return tuple(o.option_id for o in self.options)

    def of_kind(self, kind: ExplorationKind) -> tuple[ExplorationOption, ...]:
        """The options of ``kind``, in order."""
        return tuple(o for o in self.options if o.kind == kind)

    def has(self, option_id: str) -> bool:
        """Whether an option has this id (as a model may write it)."""
        return self.find(option_id) is not None

    def find(self, option_id: str) -> ExplorationOption | None:
        """The option with this id (as a model may write it), or None."""
        wanted = normalise_option_id(option_id)
        return next((o for o in self.options if o.option_id == wanted), None)

    def get(self, option_id: str) -> ExplorationOption:
        """The option with this id (as a model may write it); raises :class:`NodeNotFound`."""
        option = self.find(option_id)
        if option is None:
            raise NodeNotFound(f"no exploration option {option_id!r} (options: {', '.join(self.ids) or 'none'})")
        return option

    def get_view(self, option_id: str) -> ViewData:
        """The view of refinement option ``option_id``; raises :class:`NodeNotFound`."""
        wanted = normalise_option_id(option_id)
        view = next((v for v in self.refinement_views if str(v.view_id) == wanted), None)
        if view is None:
            raise NodeNotFound(
                f"no refinement option {option_id!r} (refinement options: "
                f"{', '.join(str(v.view_id) for v in self.refinement_views) or 'none'})"
            )
        return view


class RefinementRequestLike(Protocol):
    """What the VLM asked of a view refinement (``obsgraph.reasoning``'s ``RefinementRequest`` fits)."""

    @property
    def view_id(self) -> str:
        """The view to refine (``"V12"``)."""
        ...

    @property
    def region_description(self) -> str:
        """The task-relevant region of that view, in a few words."""
        ...

    @property
    def strategy(self) -> RefinementStrategy:
        """``"closer"``, ``"wider"`` or ``"different_angle"``."""
        ...


@dataclass(frozen=True, slots=True)
class NavigationTarget:
    """Where a chosen option sends the agent (world frame, metres, radians).

    Attributes:
        x: target x.
        y: target y.
        yaw: heading to take at the target (counter-clockwise from +x).
        option_id: the chosen option.
        kind: its kind.
        reason: how the target was obtained.
        refinement: the refinement computation, for a refinement option; else None.
    """

    x: float
    y: float
    yaw: float
    option_id: str
    kind: ExplorationKind
    reason: str
    refinement: RefinementTarget | None = None

    def as_move_to(self) -> MoveTo:
        """The action that walks there and turns to :attr:`yaw`."""
        return MoveTo(self.x, self.y, self.yaw)


def build_option_set(
    frontiers: Sequence[Frontier],
    retrieved_room_ids: Sequence[NodeId],
    agent_room: RoomContext | None,
    retrieved_views: Sequence[ViewData],
    grid: OccupancyGrid,
    agent_xy: ArrayLike,
    agent_yaw: float,
    config: OptionSetConfig | None = None,
) -> OptionSet:
    """Activate and render the exploration options of one step (module docstring).

    Args:
        frontiers: the current frontiers (e.g. :attr:`FrontierTracker.frontiers`).
        retrieved_room_ids: the rooms retrieval returned.
        agent_room: the room the agent is in, with its clusters and views; None when it is in
            no known room.
        retrieved_views: the views retrieval returned, in retrieval order.
        grid: the occupancy grid (distances, projections, the map).
        agent_xy: the agent's ``(x, y)`` in metres.
        agent_yaw: the agent's heading in radians.
        config: settings (defaults when None).

    Raises:
        FormatError: malformed inputs, or repeated ids.
    """
    config = OptionSetConfig() if config is None else config
    agent = np.asarray(agent_xy, dtype=np.float64)
    if agent.shape != (2,) or not np.all(np.isfinite(agent)):
        raise FormatError(f"agent_xy must be one finite position (x, y), got {agent_xy!r}")
    if not _is_number(agent_yaw):
        raise FormatError(f"agent_yaw must be a finite number of radians, got {agent_yaw!r}")
    if not all(isinstance(r, NodeId) and r.layer is Layer.ROOM for r in retrieved_room_ids):
        raise FormatError(f"retrieved_room_ids must be room ids, got {[str(r) for r in retrieved_room_ids]}")
    if not all(isinstance(v, ViewData) for v in retrieved_views):
        raise FormatError("retrieved_views must be ViewData records")
    if agent_room is not None and not isinstance(agent_room, RoomContext):
        raise FormatError(f"agent_room must be a RoomContext or None, got {type(agent_room).__name__}")
    path_field = geodesic_distance_field(grid, agent)
    activated: list[ExplorationKind] = ["frontier"]
    options = [_frontier_option(f, grid, path_field, agent, float(agent_yaw)) for f in frontiers]
    if agent_room is not None and agent_room.room_id in set(retrieved_room_ids):
        activated.append("room_exploration")
        options.extend(_room_options(agent_room, retrieved_views, grid, path_field, agent, float(agent_yaw), config))
    if retrieved_views:
        activated.append("view_refinement")
        options.extend(_refinement_option(view) for view in retrieved_views)
    return OptionSet(options=tuple(options), activated_kinds=tuple(activated), refinement_views=tuple(retrieved_views))


def resolve_choice(
    option_set: OptionSet,
    option_id: str,
    refinement_request: RefinementRequestLike | None,
    segmenter: Segmenter | None,
    grid: OccupancyGrid,
    config: OptionSetConfig | None = None,
) -> NavigationTarget:
    """The navigation target of the chosen option: the only place a choice becomes coordinates.

    Frontier and room options return their precomputed targets (a refinement request given with
    them is ignored). A refinement option needs ``refinement_request`` for its view: the
    segmenter turns the region description into a mask of the view, and the strategy's preset
    computes the viewpoint on ``grid``.

    Raises:
        NodeNotFound: no option has ``option_id``.
        FormatError: a refinement option without a request, or a request for another view.
        ConfigError: a refinement option with no segmenter, or an unknown strategy.
        NavigationError: the segmenter finds no such region, or the region cannot be located.
        TargetNotNavigable: no navigable viewpoint for the strategy.
    """
    config = OptionSetConfig() if config is None else config
    option = option_set.get(option_id)
    if option.has_target:
        x, y, yaw = option.get_target()
        return NavigationTarget(
            x=x,
            y=y,
            yaw=yaw,
            option_id=option.option_id,
            kind=option.kind,
            reason=f"the precomputed target of {option.kind.replace('_', ' ')} {option.option_id}",
        )
    if refinement_request is None:
        raise FormatError(f"view refinement {option.option_id} needs a request: a region description and a strategy")
    if normalise_option_id(refinement_request.view_id) != option.option_id:
        raise FormatError(
            f"the refinement request is for view {refinement_request.view_id!r}, "
            f"not the chosen option {option.option_id}"
        )
    if segmenter is None:
        raise ConfigError(f"view refinement {option.option_id} needs a segmenter")
    view = option_set.get_view(option.option_id)
    frame = view.observation
    description = refinement_request.region_description
    segmentation = segmenter.segment(frame.rgb, description, instance_ids=frame.instance_ids)
    if segmentation.mask is None:
        raise NavigationError(f"the segmenter found no {description!r} in view {option.option_id}")
    target = refinement_target(
        segmentation.mask,
        frame.depth,
        frame.world_T_cam,
        frame.intrinsics,
        refinement_request.strategy,
        grid,
        config.refinement,
    )
    return NavigationTarget(
        x=target.target_xy[0],
        y=target.target_xy[1],
        yaw=target.target_yaw,
        option_id=option.option_id,
        kind=option.kind,
        reason=f"refine {option.option_id} ({description}): {target.reason}",
        refinement=target,
    )


# ----------------------------------------------------------------------------- construction


def _frontier_option(
    frontier: Frontier,
    grid: OccupancyGrid,
    path_field: NDArray[np.float64],
    agent: NDArray[np.float64],
    agent_yaw: float,
) -> ExplorationOption:
    target = (float(frontier.target_xy[0]), float(frontier.target_xy[1]))
    where = _whereabouts(grid, path_field, agent, agent_yaw, target)
    previous = ", the frontier the robot was heading to" if frontier.matched_previous_choice else ""
    return ExplorationOption(
        option_id=frontier.name,
        kind="frontier",
        description=f"frontier {frontier.name}, {where}, towards unexplored space{previous}",
        images=(frontier.image,) if frontier.image is not None else (),
        labels=(),
        target_xy=target,
        target_yaw=float(frontier.target_yaw),
        source_ids=(frontier.name,),
        image_instance_ids=(frontier.image_instance_ids,) if frontier.image is not None else (),
    )


def _room_options(
    room: RoomContext,
    retrieved_views: Sequence[ViewData],
    grid: OccupancyGrid,
    path_field: NDArray[np.float64],
    agent: NDArray[np.float64],
    agent_yaw: float,
    config: OptionSetConfig,
) -> list[ExplorationOption]:
    """One option per cluster of the agent's room, with the projected views and the map."""
    if not room.targets:
        return []
    drawing = config.room_exploration
    ordered = list(retrieved_views) + [v for v in room.views if v.view_id not in {r.view_id for r in retrieved_views}]
    shown: list[tuple[ViewData, NDArray[np.uint8], tuple[str, ...]]] = []
    unseen = {t.cluster_id for t in room.targets}
    for view in ordered:
        if len(shown) >= config.max_room_views or not unseen:
            break
        frame = view.observation
        projected = project_targets_onto_view(
            grid, room.targets, frame.rgb, frame.world_T_cam, frame.intrinsics, depth=frame.depth, config=drawing
        )
        if unseen & set(projected.projected_ids):
            shown.append((view, projected.image, projected.projected_ids))
            unseen -= set(projected.projected_ids)
    room_map = np.asarray(draw_room_exploration_map(grid, room.targets, agent, agent_yaw, room.mask, drawing))
    cell_area = grid.config.cell_size_m**2
    options = []
    for target in room.targets:
        views = [(view, image) for view, image, ids in shown if target.cluster_id in ids]
        marked = [str(view.view_id) for view, _ in views]
        where = _whereabouts(grid, path_field, agent, agent_yaw, target.target_xy)
        pictures = f"marked in {', '.join(marked)} and on the map" if marked else "marked on the map"
        options.append(
            ExplorationOption(
                option_id=target.cluster_id,
                kind="room_exploration",
                description=(
                    f"unexplored part {target.cluster_id} of the {room.name} ({target.n_cells * cell_area:.1f} m² not "
                    f"seen yet), its viewpoint {where}; {pictures}"
                ),
                images=(*(image for _, image in views), room_map),
                labels=room.object_labels,
                target_xy=target.target_xy,
                target_yaw=target.target_yaw,
                source_ids=(str(room.room_id), *marked),
                image_instance_ids=(*(view.observation.instance_ids for view, _ in views), None),
            )
        )
    return options


def _refinement_option(view: ViewData) -> ExplorationOption:
    shows = ", ".join(dict.fromkeys(view.object_labels)) or "no detected objects"
    return ExplorationOption(
        option_id=str(view.view_id),
        kind="view_refinement",
        description=f"retrieved view {view.view_id} showing: {shows}",
        images=(view.observation.rgb,),
        labels=view.object_labels,
        target_xy=None,
        target_yaw=None,
        source_ids=(str(view.view_id),),
        image_instance_ids=(view.observation.instance_ids,),
    )


def _whereabouts(
    grid: OccupancyGrid,
    path_field: NDArray[np.float64],
    agent: NDArray[np.float64],
    agent_yaw: float,
    target_xy: tuple[float, float],
) -> str:
    """``"4.2 m away, ahead-left"``: the path length to the target (straight when it is off the
    agent's island) and its direction relative to the agent's heading."""
    offset = np.asarray(target_xy) - agent
    row, col = grid.world_to_cell(np.asarray(target_xy))
    inside = 0 <= row < grid.shape[0] and 0 <= col < grid.shape[1]
    path = float(path_field[row, col]) if inside else math.inf
    distance = path if math.isfinite(path) else float(np.hypot(*offset))
    if np.hypot(*offset) < 1e-9:
        return f"{distance:.1f} m away, here"
    relative = math.atan2(offset[1], offset[0]) - agent_yaw
    sector = int(round(math.degrees(relative) / 45.0)) % 8
    return f"{distance:.1f} m away, {_DIRECTIONS[sector]}"


def _is_number(value: object) -> TypeGuard[float]:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def _check_labels(labels: tuple[str, ...], what: str) -> None:
    if not isinstance(labels, tuple) or not all(isinstance(label, str) and label.strip() for label in labels):
        raise FormatError(f"{what} must be a tuple of non-empty strings, got {labels!r}")
