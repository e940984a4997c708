"""Costs that grow with the input as the input does (issue 39): compiling a large KB
and importing a long transcript. Judged by counts (attribute reads, simulated actions),
never by wall time."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from neuroceril.formats.kb import parse_kb
from neuroceril.inference import infer


def _distinct_kb(n: int) -> str:
    """A KB of n three-effect schemas that all begin differently (n roots in the trie)."""
    return "".join(
        f"""(schema (task{i} obj loc)
  (effect (grasp{i} gripper obj) (not (eq 'DockDrawer (try (prop obj 'identity)))))
  (effect (carry{i} gripper loc) (eq loc 'place{i}))
  (effect (release gripper)))
"""
        for i in range(n)
    )


def _node_reads(monkeypatch: pytest.MonkeyPatch, n: int) -> int:
    """Reads of an effect node's type while compiling a KB of n schemas."""
    reads = 0

    class Counted(infer._Node):
        def __getattribute__(self, name: str):
            nonlocal reads
            if name == "type":
                reads += 1
            return super().__getattribute__(name)

    monkeypatch.setattr(infer, "_Node", Counted)
    infer.kb_source(parse_kb(_distinct_kb(n), f"kb{n}.kb"))
    return reads


def test_compiling_a_kb_costs_what_its_schemas_do(monkeypatch):
    # Finding a path's node scanned every root: 1,000 schemas that begin differently
    # read 508,501 node types, 2,000 read 2,017,001 (x4). Now a dict finds it: 9,001
    # and 18,001.
    small, large = _node_reads(monkeypatch, 1000), _node_reads(monkeypatch, 2000)
    assert large <= 2.1 * small
    assert small <= 20 * 1000


def _reader_positions(monkeypatch: pytest.MonkeyPatch, text: str) -> tuple[int, int]:
    """(source positions the LISP reader makes, tokens it yields) reading a KB's text."""
    from neuroceril.formats import reader

    made = 0

    class Counted(reader.Pos):
        def __init__(self, *args: object) -> None:
            nonlocal made
            made += 1
            super().__init__(*args)

    tokens = sum(1 for _ in reader._tokens(text, "kb.kb"))
    monkeypatch.setattr(reader, "Pos", Counted)
    parse_kb(text, "kb.kb")
    monkeypatch.undo()
    return made, tokens


def test_reading_a_kb_costs_what_its_tokens_do(monkeypatch):
    # The tokenizer stepped a character at a time between tokens and made a source
    # position at each step (every blank and line break too): a KB of 5,000 schemas
    # (980,560 characters, 270,000 tokens) made 425,000. Now it skips what separates
    # tokens a match at a time and makes one position a token.
    half, whole = _distinct_kb(2500), _distinct_kb(5000)
    assert len(whole) > 900_000
    made_half, tokens_half = _reader_positions(monkeypatch, half)
    made, tokens = _reader_positions(monkeypatch, whole)
    assert made == tokens and made_half == tokens_half
    assert tokens <= 2.01 * tokens_half and tokens < len(whole) / 3


def _copies(shared: Path, name: str, k: int) -> dict:
    """A transcript of the authors' demo `name` done k times over."""
    data = json.loads((shared / "corpus" / "ceril_baxter" / f"demo_{name}.json").read_text())
    return {"name": f"{name}_x{k}", "kind": "demo", "steps": data["steps"] * k}


def _simulated(monkeypatch: pytest.MonkeyPatch, data: dict) -> tuple[int, object]:
    """Actions the importer simulates (its world checks) to import `data`, and the demo."""
    from neuroceril.robot import importer

    count = 0
    real = importer.simulate

    def simulate(world, actions):
        nonlocal count
        actions = list(actions)
        count += len(actions)
        return real(world, actions)

    monkeypatch.setattr(importer, "simulate", simulate)
    demo = importer.parse_transcript(data, "x.json")
    return count, demo


def test_importing_a_transcript_costs_what_its_steps_do(monkeypatch, shared):
    # Serialising simulated the whole demonstration again at every grasp: 8 copies of
    # um simulated 32,760 actions, 16 copies 130,416 (x4). Now a block already
    # contiguous is not checked: 624 and 1,248.
    small, d8 = _simulated(monkeypatch, _copies(shared, "um", 8))
    large, d16 = _simulated(monkeypatch, _copies(shared, "um", 16))
    assert len(d16.actions) == 2 * len(d8.actions)
    assert large <= 2.2 * small
    assert small <= 3 * len(d8.actions)


def _two_hands(k: int) -> tuple[dict, list]:
    """Both hands move k blocks each to the table, their actions interleaved."""
    from neuroceril.formats.demo import Action

    objects: dict = {"left_gripper": {"gripping": "none"}, "right_gripper": {"gripping": "none"}}
    objects["table"] = {"identity": "Block"}
    actions = []
    for i in range(k):
        objects[f"l{i}"] = {"identity": "Block"}
        objects[f"r{i}"] = {"identity": "Block"}
        for kind, extra in (("move_arm_and_grasp", "{}{i}"), ("move_grasped_object", "table")):
            for hand in ("left", "right"):
                args = (f"{hand}_gripper", extra.format(hand[0], i=i))
                actions.append(Action(kind, args + (("true",) if extra == "table" else ())))
        actions += [Action("release", ("left_gripper",)), Action("release", ("right_gripper",))]
    return objects, actions


def test_serialising_two_hands_costs_what_its_steps_do(monkeypatch):
    # Every block is pulled forward (left, then right): each was checked by simulating
    # the whole demonstration: 20 blocks a hand simulated 4,920 actions, 40 19,440 (x4);
    # now each over its span: 420 and 840.
    from neuroceril.robot import importer

    counts, orders = [], []
    for k in (20, 40):
        objects, actions = _two_hands(k)
        count = 0
        real = importer.simulate

        def simulate(world, acts, real=real):
            nonlocal count
            acts = list(acts)
            count += len(acts)
            return real(world, acts)

        monkeypatch.setattr(importer, "simulate", simulate)
        out = importer._serialize(actions, objects)
        monkeypatch.undo()
        counts.append(count)
        orders.append([str(a.args[0])[0] for a in out])
    assert orders[0] == ["l", "l", "l", "r", "r", "r"] * 20
    assert counts[1] <= 2.2 * counts[0] and counts[0] <= 12 * 120


def test_serialising_keeps_what_it_did(shared):
    # the battery's transcripts import as the battery's demos (the order is unchanged)
    from neuroceril.formats.data import demo_path
    from neuroceril.formats.demo import load_demo
    from neuroceril.robot.importer import load_transcript

    for name in ("um", "swap_red_with_green_1", "replace_red_with_green_2"):
        demo = load_transcript(shared / "corpus" / "ceril_baxter" / f"demo_{name}.json")
        want = load_demo(demo_path(name))
        assert [str(a) for a in demo.actions] == [str(a) for a in want.actions], name
