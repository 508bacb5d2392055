"""Malformed game files, shared by the Python-API and the CLI tests.

Each row: an id, a function making the file text from the Case 1 game's
dict, and the part of the error message that must appear.
"""

import json

from lqverify import paper_case
from lqverify.game import game_to_dict


def case1_dict():
    return game_to_dict(paper_case(1))


def _mutate(key, value):
    def f(data):
        data[key] = value
        return json.dumps(data)
    return f


def _delete(key):
    def f(data):
        del data[key]
        return json.dumps(data)
    return f


NONSYM = [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]

#: (id, how the file text is made from the Case 1 dict, expected message part)
BAD_GAME_FILES = [
    ("wrong-shape-B", _mutate("B", [[1.0], [2.0]]),
     "Incompatible dimensions of B matrix; expected (3, 1) but found (2, 1)"),
    ("wrong-shape-Q", _mutate("Q", [[1.0, 0.0], [0.0, 1.0]]),
     "Incompatible dimensions of Q matrix; expected (3, 3) but found (2, 2)"),
    ("non-square-A", _mutate("A", [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
     "A matrix; expected a square matrix but found (2, 3)"),
    ("nan", lambda d: json.dumps({**d, "A": [[float("nan"), 0, 0], [0, 1, 0], [0, 0, 1]]}),
     "A has a non-finite entry: A[0, 0] = nan"),
    ("inf", lambda d: json.dumps({**d, "C": [[float("inf")], [0], [0]]}),
     "C has a non-finite entry: C[0, 0] = inf"),
    ("non-symmetric-Q", _mutate("Q", NONSYM), "Q is not symmetric"),
    ("indefinite-Ru", _mutate("Ru", [[-1.0]]),
     "Ru must be positive definite; its smallest eigenvalue is -1"),
    ("indefinite-Rv", _mutate("Rv", [[0.0]]),
     "Rv must be positive definite; its smallest eigenvalue is 0"),
    ("singular-Sigma0", _mutate("Sigma0", [[1.0, 0, 0], [0, 0, 0], [0, 0, 1]]),
     "Sigma0 must be positive definite"),
    ("missing-key", _delete("Rv"), "the game is missing the key(s) Rv"),
    ("unknown-key", _mutate("Sigma_0", [[1.0]]), "unknown key(s) 'Sigma_0'"),
    ("non-numeric", _mutate("A", [[1.0, "x", 0.0], [0, 1, 0], [0, 0, 1]]),
     'A[0][1] is not a number: "x"'),
    ("boolean-entry", _mutate("Ru", [[True]]), "Ru[0][0] is not a number: true"),
    ("ragged", _mutate("A", [[1.0, 0.0, 0.0], [0.0, 1.0], [0.0, 0.0, 1.0]]),
     "A is ragged: row 1 has 2 entries, expected 3"),
    ("string-matrix", _mutate("Rv", "1.0"), "Rv must be a non-empty list of rows; found str"),
    ("flat-A", _mutate("A", [1.0, 0.0, 0.0]), "A is a flat list of 3 numbers"),
    ("not-an-object", lambda d: "[1, 2, 3]", "a game must be a JSON object"),
    ("empty-file", lambda d: "", "is empty"),
    ("whitespace-file", lambda d: "  \n", "is empty"),
    ("not-json", lambda d: "A = [[1]]", "is not valid JSON: Expecting value at line 1 column 1"),
    ("truncated-json", lambda d: json.dumps(d)[:50], "is not valid JSON"),
]
