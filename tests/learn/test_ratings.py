"""Ratings input: JIGSAWS meta files and generic CSV, graphs per group, errors with file:line."""

import numpy as np
import pytest

from peg_studio.errors import PegError
from peg_studio.learn.graph import node_weights
from peg_studio.learn.ratings import (
    JIGSAWS_CRITERIA,
    RatingsFormatError,
    learn_rating_graphs,
    ratings_z,
    read_jigsaws_meta,
    read_ratings,
    read_ratings_csv,
)

# Written in the JIGSAWS meta-file layout (tabs, CRLF, a doubled tab, a blank line),
# with hand-chosen ratings; the real dataset is not redistributable.
META = (
    "Knot_Tying_E001\tE\t27\t4\t5\t5\t4\t4\t5\r\n"
    "Knot_Tying_E002\t\tE\t27\t3\t4\t5\t5\t5\t5\r\n"
    "Knot_Tying_N001\tN\t13\t2\t2\t2\t2\t2\t3\r\n"
    "\r\n"
    "Knot_Tying_N002\tN\t12\t3\t2\t1\t2\t2\t2\r\n"
    "Knot_Tying_I001\tI\t18\t3\t3\t3\t3\t3\t3\r\n"
    "Knot_Tying_I002\tI\t18\t3\t3\t3\t3\t3\t3  \r\n"
)


@pytest.fixture
def meta_file(tmp_path):
    path = tmp_path / "meta_file_Knot_Tying.txt"
    path.write_bytes(META.encode())
    return path


def edge_set(learned):
    return {(u, v): w for u, v, w in learned.graph.edges(data="weight")}


def test_reads_the_meta_file(meta_file):
    ratings = read_jigsaws_meta(meta_file)
    assert ratings.criteria == JIGSAWS_CRITERIA == ("TR", "SNH", "TM", "FO", "P", "Q")
    assert ratings.demos[0] == "Knot_Tying_E001" and len(ratings.demos) == 6
    assert ratings.groups == ("E", "E", "N", "N", "I", "I")
    assert ratings.group_names() == ("E", "N", "I")
    assert ratings.values[1].tolist() == [3, 4, 5, 5, 5, 5]
    assert not ratings.values.flags.writeable
    assert read_ratings(meta_file).demos == ratings.demos


def test_ratings_map_affinely_to_unit_interval():
    assert ratings_z([[1, 2, 3, 4, 5]]).tolist() == [[0.0, 0.25, 0.5, 0.75, 1.0]]
    assert ratings_z([[0, 10]], (0, 10)).tolist() == [[0.0, 1.0]]


def test_golden_graphs_per_skill_group_and_overall(meta_file):
    graphs = learn_rating_graphs(read_jigsaws_meta(meta_file))
    assert set(graphs.groups) == {"E", "N", "I"}
    # Experts: column sums TR 7, SNH 9, TM 10, FO 9, P 9, Q 10 (ratings; /4 in Z units).
    # TM, Q -> SNH, FO, P (1/4) -> TR (2/4); TM, Q -> TR (3/4); equal sums: no edge.
    expected_expert = {}
    for top in ("TM", "Q"):
        for middle in ("SNH", "FO", "P"):
            expected_expert[(top, middle)] = 0.25
        expected_expert[(top, "TR")] = 0.75
    for middle in ("SNH", "FO", "P"):
        expected_expert[(middle, "TR")] = 0.5
    expert = graphs.groups["E"]
    assert edge_set(expert) == pytest.approx(expected_expert)
    raw = {n: expert.graph.nodes[n]["raw_weight"] for n in JIGSAWS_CRITERIA}
    assert raw == {"TM": 6, "Q": 6, "SNH": 4, "FO": 4, "P": 4, "TR": 1}
    e6, e4, e1 = np.exp(6), np.exp(4), np.exp(1)
    total = 2 * e6 + 3 * e4 + e1
    assert node_weights(expert.graph, JIGSAWS_CRITERIA) == pytest.approx(
        [e1 / total, e4 / total, e6 / total, e4 / total, e4 / total, e6 / total]
    )
    # Novices: sums TR 5, SNH 4, TM 3, FO 4, P 4, Q 5.
    novice_raw = {n: graphs.groups["N"].graph.nodes[n]["raw_weight"] for n in JIGSAWS_CRITERIA}
    assert novice_raw == {"TR": 6, "Q": 6, "SNH": 4, "FO": 4, "P": 4, "TM": 1}
    # Intermediates rated 3 everywhere: no edge, uniform weights.
    assert graphs.groups["I"].graph.number_of_edges() == 0
    assert node_weights(graphs.groups["I"].graph) == pytest.approx(np.full(6, 1 / 6))
    # All trials: sums TR 18, SNH 19, TM 19, FO 19, P 19, Q 21.
    overall = graphs.overall
    expected_overall = {("Q", m): 0.5 for m in ("SNH", "TM", "FO", "P")}
    expected_overall.update({(m, "TR"): 0.25 for m in ("SNH", "TM", "FO", "P")})
    expected_overall[("Q", "TR")] = 0.75
    assert edge_set(overall) == pytest.approx(expected_overall)
    assert overall.graph.graph["demonstrations"] == 6
    assert not any(hard for _, hard in overall.graph.nodes(data="hard"))


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("Knot_Tying_B001\tN\t13\t2\t2\t2\t2\t2", "expected 9 whitespace-separated fields"),
        ("Knot_Tying_B001\tX\t13\t2\t2\t2\t2\t2\t3", "unknown skill letter 'X'"),
        ("Knot_Tying_B001\tN\t14\t2\t2\t2\t2\t2\t3", "GRS 14 is not the sum of the six ratings"),
        ("Knot_Tying_B001\tN\t16\t2\t2\t6\t2\t2\t2", "TM rating 6 is outside 1..5"),
        ("Knot_Tying_B001\tN\t10\t0\t2\t2\t2\t2\t2", "TR rating 0 is outside 1..5"),
        ("Knot_Tying_B001\tN\t13\t2\t2\t2\t2\t2.5\t3", "P rating '2.5' is not an integer"),
        ("Knot_Tying_B001\tN\tx\t2\t2\t2\t2\t2\t3", "GRS 'x' is not an integer"),
    ],
)
def test_meta_file_errors_name_file_and_line(tmp_path, line, message):
    path = tmp_path / "meta_file_Suturing.txt"
    path.write_text("Suturing_B001\tE\t30\t5\t5\t5\t5\t5\t5\n\n" + line + "\n")
    with pytest.raises(RatingsFormatError, match=message) as caught:
        read_jigsaws_meta(path)
    assert str(caught.value).startswith(f"{path}:3: ")
    assert caught.value.line == 3
    assert isinstance(caught.value, PegError) and isinstance(caught.value, ValueError)


def test_empty_and_missing_files(tmp_path):
    empty = tmp_path / "meta_file_Empty.txt"
    empty.write_text("\n\n")
    with pytest.raises(RatingsFormatError, match="no trials"):
        read_jigsaws_meta(empty)
    with pytest.raises(RatingsFormatError, match="cannot read"):
        read_ratings(tmp_path / "absent.txt")


def test_generic_csv_with_names_and_groups(tmp_path):
    path = tmp_path / "ratings.csv"
    path.write_text("Demo,speed,Group,care\nrun1,5,fast,1\n\nrun2,4.5,fast,2\nrun3,1,slow,5\n")
    ratings = read_ratings(path)
    assert ratings.criteria == ("speed", "care")
    assert ratings.demos == ("run1", "run2", "run3")
    assert ratings.groups == ("fast", "fast", "slow")
    assert ratings.values.tolist() == [[5, 1], [4.5, 2], [1, 5]]
    graphs = learn_rating_graphs(ratings)
    # Z: speed 1, 0.875, 0 (sum 1.875); care 0, 0.25, 1 (sum 1.25) -> speed -> care 0.625
    assert edge_set(graphs.overall) == pytest.approx({("speed", "care"): 0.625})
    assert edge_set(graphs.groups["fast"]) == pytest.approx({("speed", "care"): 1.625})
    assert edge_set(graphs.groups["slow"]) == pytest.approx({("care", "speed"): 1.0})


def test_generic_csv_without_optional_columns_and_other_scale(tmp_path):
    path = tmp_path / "scores.csv"
    path.write_text("a,b,c\n0,10,5\n")
    ratings = read_ratings_csv(path, scale=(0, 10))
    assert ratings.demos == ("row1",) and ratings.groups is None
    assert ratings.group_names() == ()
    graphs = learn_rating_graphs(ratings, aggregate="votes")
    assert graphs.groups == {}
    assert set(graphs.overall.graph.edges) == {("b", "a"), ("b", "c"), ("c", "a")}


@pytest.mark.parametrize(
    ("content", "line", "message"),
    [
        ("demo,a,b\nr1,1,2\nr2,1\n", 3, "expected 3 columns as in the header, found 2"),
        ("demo,a,b\nr1,1,7\n", 2, "b rating 7 is outside 1..5"),
        ("demo,a,b\nr1,one,2\n", 2, "a rating 'one' is not a number"),
        ("demo,a,b\nr1,nan,2\n", 2, "a rating nan is not finite"),
        ("demo,group,a\nr1,,2\n", 2, "empty group"),
        ("a,A,b\n1,2,3\n", 1, "repeated column names: a"),
        ("demo,group\nr1,x\n", 1, "named criterion columns"),
    ],
)
def test_csv_errors_name_file_and_line(tmp_path, content, line, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(RatingsFormatError, match=message) as caught:
        read_ratings(path)
    assert str(caught.value).startswith(f"{path}:{line}: ")


def test_csv_without_rows(tmp_path):
    path = tmp_path / "header_only.csv"
    path.write_text("a,b\n")
    with pytest.raises(RatingsFormatError, match="no rows"):
        read_ratings(path)
    path.write_text("")
    with pytest.raises(RatingsFormatError, match="empty file"):
        read_ratings(path)


def test_a_surveys_columns_are_read_and_careless_raters_left_out(tmp_path):
    path = tmp_path / "survey.csv"
    path.write_text(
        "rater,batch,demo,attention,overall,priority,speed,care\n"
        "R1,b1,d1,pass,3,care>speed,5,1\n"
        "R2,b1,d1,fail,1,speed>care,2,4\n"
        "R2,b1,d2,fail,1,speed>care,2,4\n"
    )
    ratings = read_ratings_csv(path)
    assert ratings.criteria == ("speed", "care")
    assert ratings.survey["priority"][0] == ("care", "speed")
    assert ratings.survey["overall"] == (3, 1, 1)
    assert ratings.careless_raters() == ("R2",)
    assert ratings.attentive().demos == ("d1",)
    no_check = tmp_path / "no-check.csv"
    no_check.write_text("rater,batch,demo,speed,care\nR1,b1,d1,5,1\n")
    assert read_ratings_csv(no_check).careless_raters() == ()
    bad = tmp_path / "bad.csv"
    bad.write_text("rater,batch,demo,priority,speed,care\nR1,b1,d1,speed>speed,5,1\n")
    with pytest.raises(RatingsFormatError, match=r"bad.csv:2: priority 'speed>speed' does not"):
        read_ratings_csv(bad)
