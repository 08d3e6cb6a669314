"""Query parsing: target, relation, reference (and its open/closed state), clear errors."""
import pytest

from perception.query import RELATIONS, Query, QueryError, parse_query


@pytest.mark.parametrize(
    "text, target, relation, reference, state",
    [
        ("apple", "apple", None, None, None),
        ("  An Apple. ", "apple", None, None, None),
        ("apple in fridge", "apple", "in", "fridge", None),
        ("fork in the open cabinet", "fork", "in", "cabinet", "open"),
        ("bread above cabinet", "bread", "above", "cabinet", None),
        ("mug on the left of the sink", "mug", "on the left of", "sink", None),
        ("mug on the right of sink", "mug", "on the right of", "sink", None),
        ("keys in front of the closed top drawer", "keys", "in front of", "top drawer", "closed"),
        ("onion behind kettle", "onion", "behind", "kettle", None),
        ("cup under countertop_0", "cup", "under", "countertop_0", None),
        ("cup on countertop", "cup", "on", "countertop", None),
        ("cup below the shelf", "cup", "under", "shelf", None),
        ("red mug inside fridge", "red mug", "in", "fridge", None),
    ],
)
def test_parse(text, target, relation, reference, state):
    q = parse_query(text)
    assert (q.target, q.relation, q.reference, q.reference_state) == (target, relation, reference, state)
    assert q.relation is None or q.relation in RELATIONS
    assert q.phrases == [target] + ([reference] if reference else [])


@pytest.mark.parametrize(
    "text",
    ["", "   ", "in fridge", "apple in", "apple in the", "the", "apple in box on table",
     "apple! in fridge", "open apple", "the apple in the open", 42],
)
def test_malformed_queries_raise(text):
    with pytest.raises(QueryError):
        parse_query(text)


def test_query_error_is_value_error_and_str_round_trips():
    assert issubclass(QueryError, ValueError)
    q = parse_query("fork in the open cabinet")
    assert str(q) == "fork in open cabinet"
    assert parse_query(str(q)) == Query(str(q), "fork", "in", "cabinet", "open")
