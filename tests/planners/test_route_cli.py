"""`ara-sim route` and the CSV reader: results on a known graph, one-line errors on bad input."""

from __future__ import annotations

import json

import pytest

from ara_sim.cli import main
from planners.edge_list import read_csv
from planners.errors import GraphError
from tests.planners.walks import brute_force_length

TRIANGLE_TAIL = "node1,node2,trail,distance,estimate\nA,B,x,1,0\nB,C,y,2,0\nC,A,z,3,0\nC,D,w,1,0\n"


def write(tmp_path, text, name="edges.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_route_json_on_postman_layout(tmp_path, capsys):
    path = write(tmp_path, TRIANGLE_TAIL)
    assert main(["route", path, "--start", "A", "--end", "D", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    members = [("A", "B", 1), ("B", "C", 2), ("C", "A", 3), ("C", "D", 1)]
    assert out["length"] == pytest.approx(brute_force_length(members, "A", "D"))
    assert out["required_length"] == pytest.approx(7.0)
    assert out["deadhead_length"] == pytest.approx(out["length"] - 7.0)
    assert out["route"][0] == "A" and out["route"][-1] == "D"
    assert len(out["route"]) == len(out["steps"]) + 1


def test_required_column(tmp_path, capsys):
    path = write(tmp_path, "node1,node2,length,required\na,b,1,1\nb,c,5,0\na,c,1,0\nc,d,1,1\n")
    assert main(["route", path, "--start", "a", "--end", "d", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    members = [("a", "b", 1), ("b", "c", 5), ("a", "c", 1), ("c", "d", 1)]
    req = [True, False, False, True]
    assert out["required_length"] == pytest.approx(2.0)
    assert out["length"] == pytest.approx(brute_force_length(members, "a", "d", req))


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty"),
        ("node1,node2,length\n", "no members"),
        ("a,b,c\n1,2,3\n", "lacks column"),
        ("node1,node2\nA,B\n", "length or distance"),
        ("node1,node2,length\nA,B\n", "fields"),
        ('node1,node2,length\n"A,B,1\n', "malformed"),
        ("node1,node2,length\nA,B,abc\n", "not a number"),
        ("node1,node2,length\nA,B,-1\n", "positive"),
        ("node1,node2,length\nA,B,0\n", "positive"),
        ("node1,node2,length\nA,B,nan\n", "positive"),
        ("node1,node2,length\nA,A,1\n", "self-loop"),
        ("node1,node2,length,required\nA,B,1,maybe\n", "required"),
        ("node1,node2,length\nA,B,1\nC,D,1\n", "disconnected"),
    ],
)
def test_bad_csv_is_one_line_nonzero_exit(tmp_path, capsys, text, message):
    path = write(tmp_path, text)
    code = main(["route", path, "--start", "A", "--end", "B"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and message in err
    if message != "disconnected":
        with pytest.raises(GraphError):
            read_csv(path)


def test_unknown_start_and_missing_file(tmp_path, capsys):
    path = write(tmp_path, TRIANGLE_TAIL)
    assert main(["route", path, "--start", "Q", "--end", "D"]) != 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'Q'" in err
    assert main(["route", str(tmp_path / "none.csv"), "--start", "A", "--end", "D"]) != 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read" in err
