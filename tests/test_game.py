"""The game object: validation, JSON I/O, the paper's cases."""

import json
import math

import numpy as np
import pytest

from lqverify import InvalidGameError, ZeroSumLQGame, load_game, paper_case, save_game
from lqverify.errors import GameFileError, LQVerifyError
from lqverify.game import game_from_dict

from tests.bad_games import BAD_GAME_FILES, case1_dict


def test_dimensions_and_defaults():
    g = ZeroSumLQGame(A=np.eye(2), B=np.ones((2, 3)), C=np.ones((2, 1)), Q=np.eye(2),
                      Ru=np.eye(3), Rv=np.eye(1))
    assert (g.d, g.m1, g.m2) == (2, 3, 1)
    assert np.array_equal(g.Sigma0, np.eye(2))


def test_game_is_immutable(case1):
    with pytest.raises(AttributeError):
        case1.A = np.eye(3)
    with pytest.raises(ValueError):
        case1.A[0, 0] = 1.0  # read-only array


def test_input_arrays_are_copied():
    A = np.eye(2)
    g = ZeroSumLQGame(A=A, B=np.ones((2, 1)), C=np.ones((2, 1)), Q=np.eye(2), Ru=[[1.0]], Rv=[[1.0]])
    A[0, 0] = 5.0
    assert g.A[0, 0] == 1.0


def test_paper_cases_match_section_6():
    # Section 6: A, B from Al-Tamimi et al. (2007); Ru = Rv = I; Sigma0 = 0.03 I.
    g1, g2 = paper_case(1), paper_case(2)
    assert g1.A[0, 1] == 0.0816012 and g1.B[2, 0] == 0.867345
    assert np.array_equal(g1.Q, np.eye(3)) and np.array_equal(g2.Q, 0.01 * np.eye(3))
    assert g1.C[2, 0] == 0.001 and g2.C[2, 0] == 0.2
    assert np.array_equal(g1.Sigma0, 0.03 * np.eye(3))
    with pytest.raises(InvalidGameError, match="Case 1 and Case 2"):
        paper_case(3)


def test_builtin_names_resolve(case1):
    assert load_game("case1") == case1
    assert load_game("case2") == paper_case(2)


def test_json_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    M = rng.standard_normal((3, 3))
    S = M @ M.T + 1e-3 * np.eye(3)
    g = ZeroSumLQGame(A=rng.standard_normal((3, 3)) / 3, B=rng.standard_normal((3, 2)),
                      C=rng.standard_normal((3, 1)) * 1e-17, Q=S, Ru=np.eye(2) * math.pi,
                      Rv=[[1 / 3]], Sigma0=S / 7, name="rt")
    path = save_game(g, tmp_path / "g.json")
    h = load_game(path)
    for key, value in g.matrices().items():
        assert np.array_equal(value, getattr(h, key)), key  # bit for bit
    assert h.name == "rt"


def test_sigma0_optional_in_files(tmp_path):
    data = case1_dict()
    del data["Sigma0"]
    (tmp_path / "g.json").write_text(json.dumps(data))
    assert np.array_equal(load_game(tmp_path / "g.json").Sigma0, np.eye(3))


def test_save_refuses_to_overwrite(tmp_path, case1):
    path = tmp_path / "g.json"
    path.write_text("precious")
    with pytest.raises(FileExistsError):
        save_game(case1, path)
    assert path.read_text() == "precious"
    save_game(case1, path, overwrite=True)
    assert load_game(path) == case1


def test_symmetry_tolerance_is_relative():
    # python-control's absolute eps test rejects a scaled symmetric Q; ours must not.
    rng = np.random.default_rng(1)
    M = rng.standard_normal((3, 3))
    Q = 1e12 * (M @ M.T + np.eye(3))
    Q[0, 1] += np.spacing(Q[0, 1])  # one ulp of asymmetry, as rounding leaves
    g = ZeroSumLQGame(A=np.eye(3) * 0.5, B=np.ones((3, 1)), C=np.ones((3, 1)), Q=Q,
                      Ru=[[1.0]], Rv=[[1.0]])
    assert g.Q[0, 1] != g.Q[1, 0]
    Q_bad = Q.copy()
    Q_bad[0, 1] *= 1 + 1e-9  # a relative asymmetry far above rounding
    with pytest.raises(InvalidGameError, match="Q is not symmetric"):
        ZeroSumLQGame(A=np.eye(3) * 0.5, B=np.ones((3, 1)), C=np.ones((3, 1)), Q=Q_bad,
                      Ru=[[1.0]], Rv=[[1.0]])


@pytest.mark.parametrize("make, message", [c[1:] for c in BAD_GAME_FILES],
                         ids=[c[0] for c in BAD_GAME_FILES])
def test_bad_game_files_python_api(tmp_path, make, message):
    path = tmp_path / "bad.json"
    path.write_text(make(case1_dict()))
    with pytest.raises(InvalidGameError) as info:
        load_game(path)
    assert message in str(info.value)
    assert isinstance(info.value, (LQVerifyError, ValueError))


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(GameFileError, match="no game file"):
        load_game(tmp_path / "nope.json")
    with pytest.raises(GameFileError, match="is a directory"):
        load_game(tmp_path)


def test_constructor_errors_name_the_matrix():
    good = dict(A=np.eye(2), B=np.ones((2, 1)), C=np.ones((2, 1)), Q=np.eye(2), Ru=[[1.0]], Rv=[[1.0]])
    with pytest.raises(InvalidGameError, match="A must be a 2-D matrix; found an array of shape"):
        ZeroSumLQGame(**{**good, "A": np.ones(2)})
    with pytest.raises(InvalidGameError, match="Incompatible dimensions of C matrix; expected"):
        ZeroSumLQGame(**{**good, "C": np.ones((3, 1))})
    with pytest.raises(InvalidGameError, match="Q must be positive semidefinite; its smallest eigenvalue is -1"):
        ZeroSumLQGame(**{**good, "Q": -np.eye(2)})
    with pytest.raises(InvalidGameError, match="Ru must be positive definite; its smallest eigenvalue is 0"):
        ZeroSumLQGame(**{**good, "Ru": [[0.0]]})
    with pytest.raises(InvalidGameError, match="non-numeric"):
        ZeroSumLQGame(**{**good, "Ru": [["a"]]})
    with pytest.raises(InvalidGameError, match="B must have at least one column"):
        ZeroSumLQGame(**{**good, "B": np.ones((2, 0))})
    # The builtin a caller would catch:
    with pytest.raises(ValueError):
        ZeroSumLQGame(**{**good, "Rv": [[np.nan]]})


def test_game_from_dict_rejects_non_mapping():
    with pytest.raises(GameFileError):
        game_from_dict([1, 2])  # type: ignore[arg-type]
