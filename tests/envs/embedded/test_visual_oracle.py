"""The visual oracle on real renders of house 7: pixel thresholds, room disambiguation, crops,
co-visibility, counting, resizing, and that it reads nothing it does not see."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from helpers.perfect_evidence import BLOCK, perfect_views

from obsgraph.core import ConfigError, FormatError, Intrinsics, Observation, camera_pose_from_yaw_pitch
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import GroundTruthTable, House, generate_house
from obsgraph.envs.embedded.questions import (
    EmbeddedQuestion,
    QuestionConfig,
    QuestionSpec,
    exact_match,
    generate_questions,
)
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.visual_oracle import OracleAnswer, OracleImage, VisualOracle, VisualOracleConfig

# House 7 (hand-checked): a purple lamp (off) in the living room, a green lamp (on) in bedroom 1;
# in the laundry room a dryer beside the washing machine; two table lamps in bedroom 2.
SEED = 7
HIGH_RES = Intrinsics.from_hfov(960, 720, 120.0)


@pytest.fixture(scope="module")
def house() -> House:
    return generate_house(SEED)


@pytest.fixture(scope="module")
def env(house: House):
    with EmbeddedEnv(house, EmbeddedEnvConfig(rig=RigConfig(), render=RenderConfig(backend="numpy"))) as e:
        yield e


@pytest.fixture(scope="module")
def oracle(house: House) -> VisualOracle:
    return VisualOracle.from_house(house)


@pytest.fixture(scope="module")
def questions(house: House) -> tuple[EmbeddedQuestion, ...]:
    return tuple(generate_questions(house, config=QuestionConfig(max_per_kind=1000)))


def _instance(house: House, category: str, room_name: str) -> int:
    return next(
        o.instance_id for o in house.objects if o.category == category and house.rooms[o.room_index].name == room_name
    )


def _question(
    questions: tuple[EmbeddedQuestion, ...],
    kind: str,
    category: str | None,
    room: str | None,
    reference: str | None = None,
) -> EmbeddedQuestion:
    """The question of ``kind`` about ``category`` (or ``reference``) in the room the house names
    ``room`` (the question itself says it by type and description: ``room_index`` tells)."""
    index = None if room is None else next(r.index for r in generate_house(SEED).rooms if r.name == room)
    return next(
        q
        for q in questions
        if q.kind == kind and q.spec.category == category and q.room_index == index and q.spec.reference == reference
    )


def look_at(
    env: EmbeddedEnv, house: House, instance_id: int, distance_m: float, intrinsics: Intrinsics | None = None
) -> Observation:
    """A view from the navigable cell of the object's room nearest ``distance_m`` from its centre
    that shows it, the camera 1.5 m high aimed at the centre."""
    obj = house.get_object(instance_id)
    centre = (np.asarray(obj.bbox_min) + np.asarray(obj.bbox_max)) / 2.0
    free = env.nav.cell_to_world(np.argwhere(env.nav.free_mask))
    free = free[house.rooms[obj.room_index].contains(free)]
    distance = np.linalg.norm(free - centre[:2], axis=1)
    for k in np.argsort(np.abs(distance - distance_m), kind="stable")[:30]:
        x, y = free[k]
        yaw = math.atan2(centre[1] - y, centre[0] - x)
        pitch = math.atan2(centre[2] - 1.5, distance[k])
        obs = env.render_pose(camera_pose_from_yaw_pitch([x, y, 1.5], yaw, pitch), intrinsics)
        if (obs.instance_ids == instance_id).any():
            return obs
    raise AssertionError(f"no view of instance {instance_id}")


def view(obs: Observation) -> OracleImage:
    return OracleImage(obs.rgb, obs.instance_ids, "view")


def crop(obs: Observation, instance_id: int) -> OracleImage:
    """The bounding box of ``instance_id``'s pixels, as a crop."""
    rows, cols = np.nonzero(obs.instance_ids == instance_id)
    window = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
    return OracleImage(np.ascontiguousarray(obs.rgb[window]), np.ascontiguousarray(obs.instance_ids[window]), "crop")


def without(image: OracleImage, instance_id: int) -> OracleImage:
    """``image`` with ``instance_id``'s pixels relabelled as background."""
    ids = np.where(image.instance_ids == instance_id, 0, image.instance_ids)
    return OracleImage(image.rgb, ids, image.kind)


def test_close_view_answers_colour_and_state_far_view_only_presence(env, house, oracle, questions) -> None:
    lamp = _instance(house, "lamp", "living room")
    state = _question(questions, "state", "lamp", "living room")
    colour = _question(questions, "colour", "lamp", "living room")
    presence = _question(questions, "presence", "lamp", "living room")
    assert (state.answer, colour.answer, presence.answer) == ("off", "purple", "yes")
    assert "room_context" in state.needs and state.evidence == (lamp,)
    close = [view(look_at(env, house, lamp, 1.0))]
    assert oracle.answer(state, close).answer == "off"
    got = oracle.answer(colour, close)
    assert (got.answer, got.confidence, got.image_indices) == ("purple", 0.9, (0,))
    assert got.pixels >= 1200 and got.limitation == "none"
    far = [view(look_at(env, house, lamp, 3.5))]
    pixels = oracle.answer(presence, far).pixels
    assert 150 <= pixels < 400
    too_small = oracle.answer(state, far)
    assert (too_small.answer, too_small.confidence, too_small.limitation) == (None, 0.0, "too_small")
    assert too_small.pixels == pixels and too_small.image_indices == (0,)
    assert oracle.answer(colour, far).answer is None
    assert oracle.answer(presence, far).answer == "yes"


def test_a_view_without_the_target_cannot_tell(env, house, oracle, questions) -> None:
    state = _question(questions, "state", "lamp", "living room")
    elsewhere = [view(look_at(env, house, _instance(house, "fridge", "kitchen"), 1.5))]
    got = oracle.answer(state, elsewhere)
    assert (got.answer, got.limitation, got.pixels) == (None, "none", 0)
    assert oracle.answer(state, []).answer is None


def test_the_named_room_picks_the_right_lamp(env, house, oracle, questions) -> None:
    state = _question(questions, "state", "lamp", "living room")
    bedroom_lamp = _instance(house, "lamp", "bedroom 1")
    bedroom_view = view(look_at(env, house, bedroom_lamp, 1.0))
    living_view = view(look_at(env, house, _instance(house, "lamp", "living room"), 1.5))
    assert house.rooms[oracle.find_room_shown(bedroom_view)].name == "bedroom 1"
    assert house.rooms[oracle.find_room_shown(living_view)].name == "living room"
    assert oracle.answer(state, [bedroom_view, living_view]).answer == "off"  # not the bigger, lit bedroom lamp
    wrong_room = oracle.answer(state, [bedroom_view])
    assert (wrong_room.answer, wrong_room.limitation) == (None, "needs_context")
    any_lamp = oracle.answer(QuestionSpec("state", "lamp"), [bedroom_view, living_view])
    assert any_lamp.answer == "on" and any_lamp.confidence == VisualOracleConfig().conflicting  # largest wins


def test_a_crop_gives_the_pixels_and_a_view_gives_the_room(env, house, oracle, questions) -> None:
    lamp = _instance(house, "lamp", "living room")
    state = _question(questions, "state", "lamp", "living room")
    detail = crop(look_at(env, house, lamp, 2.0, HIGH_RES), lamp)
    wide = view(look_at(env, house, lamp, 3.5))
    assert (detail.instance_ids == lamp).sum() >= 1200
    assert oracle.find_room_shown(detail) is None
    alone = oracle.answer(state, [detail])
    assert (alone.answer, alone.limitation) == (None, "needs_context")
    assert oracle.answer(state, [wide]).limitation == "too_small"
    both = oracle.answer(state, [wide, detail])
    assert (both.answer, both.image_indices) == ("off", (1,))
    assert oracle.answer(QuestionSpec("state", "lamp"), [detail]).answer == "off"  # no room named: the crop will do
    assert oracle.answer(QuestionSpec("state", "table lamp"), [wide, detail]).answer is None  # another category


def test_spatial_answers_need_both_objects_in_one_image(env, house, oracle, questions) -> None:
    beside = _question(questions, "next_to", None, None, "dryer")
    washer, dryer = _instance(house, "washing machine", "laundry room"), _instance(house, "dryer", "laundry room")
    assert beside.answer == "washing machine" and set(beside.evidence) == {washer, dryer}
    together = view(look_at(env, house, dryer, 1.5))
    assert (together.instance_ids == washer).sum() >= 150 and (together.instance_ids == dryer).sum() >= 150
    got = oracle.answer(beside, [together])
    assert (got.answer, got.image_indices) == ("washing machine", (0,))
    apart = oracle.answer(beside, [without(together, washer), without(together, dryer)])
    assert (apart.answer, apart.limitation) == (None, "needs_context")
    on_which = _question(questions, "on_which", "table lamp", "bedroom 1")
    nightstand = on_which.evidence[1]
    shelf_view = view(look_at(env, house, nightstand, 1.2))
    assert oracle.answer(on_which, [shelf_view]).answer == "nightstand"
    assert oracle.answer(on_which, [without(shelf_view, nightstand)]).answer is None


def test_counts_distinct_instances_across_views(env, house, oracle, questions) -> None:
    count = _question(questions, "count", "table lamp", "bedroom 2")
    first, second = count.evidence
    assert count.answer == "two" and count.text == "How many table lamps are in the bedroom with the mirror?"
    view_a = view(look_at(env, house, first, 1.0))
    view_b = view(look_at(env, house, second, 1.0))
    mirror = view(look_at(env, house, _instance(house, "mirror", "bedroom 2"), 1.5))
    # Which bedroom is "the bedroom with the mirror"? Only a view showing the mirror tells.
    assert (oracle.model_instance_ids(view_a) == _instance(house, "mirror", "bedroom 2")).sum() < 150
    assert oracle.answer(count, [view_a, view_b]).answer is None
    seen_a = {i for v in (view_a, mirror) for i in (first, second) if (oracle.model_instance_ids(v) == i).sum() >= 150}
    both = oracle.answer(count, [view_a, view_b, mirror])
    assert both.answer == "two" and both.confidence == pytest.approx(0.6)  # 3 views of bedroom 2 x 0.2
    assert oracle.answer(count, [view_a, mirror]).answer == ("one", "two")[len(seen_a) - 1]
    no_room = oracle.answer(count, [view(look_at(env, house, _instance(house, "fridge", "kitchen"), 1.5))])
    assert no_room.answer is None


def test_views_are_shrunk_to_the_model_resolution_crops_are_not(oracle) -> None:
    ids = np.zeros((960, 1280), np.int32)
    ids[100:300, 200:400] = 5  # 40,000 px at full size
    rgb = np.zeros((960, 1280, 3), np.uint8)
    small = oracle.model_instance_ids(OracleImage(rgb, ids, "view"))
    assert small.shape == (270, 360)
    assert (small == 5).sum() == pytest.approx(40_000 * (360 / 1280) ** 2, rel=0.02)
    assert (oracle.model_instance_ids(OracleImage(rgb, ids, "crop")) == 5).sum() == 40_000
    assert oracle.model_instance_ids(OracleImage(rgb, ids, "crop", resized_to=640)).shape == (480, 640)
    tiny = OracleImage(rgb[:240, :320], ids[:240, :320], "view")
    assert oracle.model_instance_ids(tiny).shape == (240, 320)  # never enlarged


def test_shrinking_a_real_view_takes_the_state_away(env, house, oracle, questions) -> None:
    lamp = _instance(house, "lamp", "living room")
    state = _question(questions, "state", "lamp", "living room")
    obs = look_at(env, house, lamp, 3.0, Intrinsics.from_hfov(1280, 960, 120.0))
    full = int((obs.instance_ids == lamp).sum())
    shrunk = oracle.answer(state, [view(obs)])
    assert shrunk.answer is None and shrunk.pixels == pytest.approx(full * (360 / 1280) ** 2, rel=0.1)
    assert oracle.answer(state, [OracleImage(obs.rgb, obs.instance_ids, "view", resized_to=1280)]).answer == "off"


def test_it_reads_nothing_it_does_not_see(env, house, questions) -> None:
    images = [
        view(look_at(env, house, _instance(house, "lamp", "living room"), 1.0)),
        view(look_at(env, house, _instance(house, "dryer", "laundry room"), 1.5)),
    ]
    visible = {int(i) for image in images for i in np.unique(image.instance_ids)}
    table = house.ground_truth()
    scrambled = GroundTruthTable(
        table.house_seed,
        tuple(
            o
            if o.instance_id in visible
            else dataclasses.replace(
                o, colour="pink", state="open", room_index=0, room_name=table.rooms[0].name, support_id=None
            )
            for o in table.objects
        ),
        table.rooms,
        table.background,
    )
    honest, blind = VisualOracle(table), VisualOracle(scrambled)
    for q in questions:
        assert honest.answer(q, images) == blind.answer(q, images), q.text


def test_plain_triples_and_bad_input(env, house, oracle, questions) -> None:
    state = _question(questions, "state", "lamp", "living room")
    obs = look_at(env, house, _instance(house, "lamp", "living room"), 1.0)
    assert oracle.answer_arrays(state, [(obs.rgb, obs.instance_ids, "view")]) == oracle.answer(state, [view(obs)])
    with pytest.raises(FormatError):
        OracleImage(obs.rgb, obs.instance_ids[:10], "view")
    with pytest.raises(FormatError):
        OracleImage(obs.rgb, obs.instance_ids.astype(np.float32), "view")
    with pytest.raises(FormatError):
        OracleImage(obs.rgb, obs.instance_ids, "panorama")  # type: ignore[arg-type]
    with pytest.raises(FormatError):
        oracle.answer("Is the lamp on?", [view(obs)])  # type: ignore[arg-type]
    with pytest.raises(FormatError):
        OracleAnswer("on", 1.5, "")
    with pytest.raises(ConfigError):
        VisualOracleConfig(presence_px=500, colour_px=400)
    with pytest.raises(ConfigError):
        VisualOracleConfig(view_max_side_px=4)


# -- perfect evidence: synthetic id buffers ------------------------------------------------------


@pytest.mark.parametrize("seed", [7, 1000, 1001, 1002, 3000, 3001, 3002, 3003])
def test_perfect_evidence_answers_every_generated_question(seed: int) -> None:
    """Given views that show exactly a question's evidence (and what names its room), the oracle
    reads the right answer for every question of the house: the spec, room descriptions
    included, is enough to find the objects meant."""
    house = generate_house(seed)
    oracle = VisualOracle.from_house(house)
    questions = generate_questions(house, seed=0)
    assert len(questions) >= 40
    for q in questions:
        got = oracle.answer(q, perfect_views(house, q))
        assert exact_match(got.answer, q), (q.text, q.answer, got)


def test_a_described_room_is_found_by_what_the_views_show() -> None:
    """ "The bedroom with the mirror": a view of the other bedroom, or of this one without the
    mirror, does not say which bedroom it is; the views with the mirror do."""
    house = generate_house(SEED)
    questions = generate_questions(house, seed=0, config=QuestionConfig(max_per_kind=1000))
    oracle = VisualOracle.from_house(house)
    count = next(q for q in questions if q.kind == "count" and q.spec.room_described_by == ("with", "mirror"))
    right = perfect_views(house, count)
    assert oracle.answer(count, right).answer == count.answer
    mirror = next(o.instance_id for o in house.objects if o.category == "mirror" and o.room_index == count.room_index)
    assert oracle.answer(count, [without(v, mirror) for v in right]).answer is None
    other = next(r.index for r in house.rooms if r.room_type == "bedroom" and r.index != count.room_index)
    floors = {b.room_index: b.instance_id for b in house.background if b.kind == "floor"}
    # The other bedroom with its own nightstands: it shows no mirror, so it is not the bedroom meant.
    ids = np.full((240, 320), floors[other], np.int32)
    for k, o in enumerate(o for o in house.objects if o.room_index == other and o.category == count.spec.category):
        ids[:BLOCK, k * BLOCK : (k + 1) * BLOCK] = o.instance_id
    assert (ids != floors[other]).any()
    elsewhere = oracle.answer(count, [OracleImage(np.zeros((240, 320, 3), np.uint8), ids, "view")])
    assert (elsewhere.answer, elsewhere.reason) == (None, "cannot tell: no view shows the bedroom with the mirror")
    sized = QuestionSpec("presence", "bed", "bedroom", room_described_by=("size", "large"))
    largest = max((r for r in house.rooms if r.room_type == "bedroom"), key=lambda r: r.area_m2)
    bed = next(o.instance_id for o in house.objects if o.category == "bed" and o.room_index == largest.index)
    ids = np.full((240, 320), floors[largest.index], np.int32)
    ids[:BLOCK, :BLOCK] = bed
    assert oracle.answer(sized, [OracleImage(np.zeros((240, 320, 3), np.uint8), ids, "view")]).answer == "yes"
    smaller = dataclasses.replace(sized, room_described_by=("size", "small"))
    assert oracle.answer(smaller, [OracleImage(np.zeros((240, 320, 3), np.uint8), ids, "view")]).answer is None
