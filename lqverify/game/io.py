"""Game files: JSON in, JSON out, bit for bit (numbers by ``repr``), with
the refusals a user needs (a YAML file, a continuous-time system, a
malformed matrix)."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import GameFileError
from .cases import BUILTIN_GAMES, builtin_game
from .model import ZeroSumLQGame
from .validate import ALL_MATRIX_KEYS, METADATA_KEYS, REQUIRED_KEYS

__all__ = ["load_game", "save_game", "game_from_dict", "game_from_bytes", "game_to_dict",
           "dumps_game"]


# ---------------------------------------------------------------------------
# JSON I/O
# ---------------------------------------------------------------------------


def _matrix_from_json(key: str, value: Any) -> list[list[float]]:
    """Check that a JSON value is a rectangular list of lists of numbers.

    A number is a ``1 x 1`` matrix (``"Ru": 1.0``); a flat list of numbers is
    one column for ``B`` and ``C`` (one input), and a ``1 x 1`` matrix when it
    has one entry, as in the constructor.
    """
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [[value]]
    elif (isinstance(value, list) and value and
          all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)):
        if key in ("B", "C"):
            value = [[x] for x in value]
        elif len(value) == 1:
            value = [value]
        else:
            raise GameFileError(
                f"{key} is a flat list of {len(value)} numbers; write it as a list of rows "
                "(a flat list is accepted only for B and C, as one input column)")
    if not isinstance(value, list) or not value:
        raise GameFileError(f"{key} must be a non-empty list of rows; found {type(value).__name__}")
    rows: list[list[float]] = []
    width = None
    for i, row in enumerate(value):
        if not isinstance(row, list):
            raise GameFileError(
                f"{key} must be a list of rows; row {i} is a {type(row).__name__}"
            )
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise GameFileError(
                f"{key} is ragged: row {i} has {len(row)} entries, expected {width}"
            )
        for j, x in enumerate(row):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise GameFileError(
                    f"{key}[{i}][{j}] is not a number: {json.dumps(x)[:40]}"
                )
        rows.append([float(x) for x in row])
    return rows


def game_from_dict(data: Mapping[str, Any], *, name: str = "") -> ZeroSumLQGame:
    """Build a game from a mapping with keys ``A, B, C, Q, Ru, Rv`` (and
    optionally ``Sigma0``, the cross weight ``N``, ``name``,
    ``description``) holding lists of rows.

    Parameters
    ----------
    data : Mapping
        The parsed JSON object (scalars stand for ``1 x 1`` matrices).
    name : str, default ""
        The label when ``data`` has no ``"name"`` (keyword-only).

    Returns
    -------
    ZeroSumLQGame

    Raises
    ------
    GameFileError
        Missing or unknown keys, non-numeric or ragged entries.
    InvalidGameError
        The matrices fail :func:`validate_game`.
    """
    if not isinstance(data, Mapping):
        raise GameFileError(
            f"a game must be a JSON object with keys {', '.join(REQUIRED_KEYS)}; "
            f"found {type(data).__name__}"
        )
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise GameFileError(f"the game is missing the key(s) {', '.join(missing)}")
    unknown = sorted(set(data) - set(ALL_MATRIX_KEYS) - set(METADATA_KEYS))
    if unknown:
        raise GameFileError(
            f"unknown key(s) {', '.join(map(repr, unknown))}; a game has "
            f"{', '.join(ALL_MATRIX_KEYS)} (Sigma0 and N optional) and optionally "
            f"{', '.join(METADATA_KEYS)}"
        )
    mats = {k: _matrix_from_json(k, data[k]) for k in ALL_MATRIX_KEYS if k in data}
    label = data.get("name", name)
    if not isinstance(label, str):
        raise GameFileError("name must be a string")
    dt = data.get("dt")
    if dt is not None and (isinstance(dt, bool) or not isinstance(dt, (int, float))):
        raise GameFileError(f"dt (the sample time) must be a number; got {dt!r}")
    return ZeroSumLQGame(**mats, name=label, dt=dt)


def dumps_game(game: ZeroSumLQGame) -> str:
    """The text :func:`save_game` writes: one key per line and one matrix
    row per line (numbers by ``repr``, so they round-trip bit for bit).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.

    Returns
    -------
    str
        JSON text ending with a newline.

    Examples
    --------
    >>> from lqverify import paper_case
    >>> print(dumps_game(paper_case(1)), end="")  # doctest: +ELLIPSIS
    {
     "A": [[0.956488, 0.0816012, -0.0005],
           [0.0741349, 0.94121, -0.000708383],
           [0.0, 0.0, 0.132655]],
    ...
     "name": "case1"
    }
    """
    data = game_to_dict(game)
    lines = []
    for key, value in data.items():
        head = f" {json.dumps(key)}: "
        if isinstance(value, list):
            rows = [json.dumps(row, allow_nan=False) for row in value]
            lines.append(head + "[" + (",\n" + " " * (len(head) + 1)).join(rows) + "]")
        else:
            lines.append(head + json.dumps(value, allow_nan=False))
    return "{\n" + ",\n".join(lines) + "\n}\n"


def game_to_dict(game: ZeroSumLQGame) -> dict[str, Any]:
    """The JSON-ready mapping of ``game``; floats are written by ``repr``,
    so :func:`game_from_dict` recovers them bit for bit.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.

    Returns
    -------
    dict
        The seven matrices as lists of rows, then ``"N"`` if the game holds
        a cross weight (a game without one is written as before the key
        existed), ``"dt"`` if it has a sample time and ``"name"`` if it has
        one.
    """
    out: dict[str, Any] = {k: v.tolist() for k, v in game.matrices().items()}
    if game.dt is not None:
        out["dt"] = game.dt
    if game.name:
        out["name"] = game.name
    return out


#: Text formats a game file is sometimes written in, by suffix: named in the
#: message that lqverify reads only JSON.
_OTHER_FORMATS = {".yaml": "YAML", ".yml": "YAML", ".toml": "TOML", ".csv": "CSV",
                  ".txt": "plain-text", ".m": "MATLAB script", ".py": "Python"}


def load_game(spec: str | os.PathLike[str]) -> ZeroSumLQGame:
    """Load a game from a JSON file, or by built-in name (``case1``, ``case2``).

    A string that names a built-in game is taken as that game even if a
    file of the same name exists: write ``./case1`` for the file.

    Parameters
    ----------
    spec : str or path-like
        A built-in name or the path of a JSON game file (the format of
        :func:`save_game`; scalars stand for ``1 x 1`` matrices).

    Returns
    -------
    ZeroSumLQGame
        Named after the file's stem (or the built-in).

    Raises
    ------
    GameFileError
        The file is missing, empty, not JSON (a YAML, TOML, binary ... file
        is named as such: lqverify reads only JSON), or malformed.
    InvalidGameError
        The matrices fail validation.
    """
    if isinstance(spec, str) and spec in BUILTIN_GAMES:
        return builtin_game(spec)
    path = Path(spec)
    if not path.exists():
        raise GameFileError(
            f"no game file {str(path)!r} and no built-in game of that name "
            f"(built-ins: {', '.join(sorted(BUILTIN_GAMES))})"
        )
    if path.is_dir():
        raise GameFileError(f"{str(path)!r} is a directory, not a game file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise GameFileError(f"cannot read game file {str(path)!r}: {exc}") from None
    return game_from_bytes(data, origin=str(path), name=path.stem)


def game_from_bytes(data: bytes, *, origin: str, name: str = "") -> ZeroSumLQGame:
    """Build a game from the bytes of a game file, with the messages of
    :func:`load_game` (which reads the file and calls this).  Batches ship
    the bytes to their workers, so that no worker needs the user's files.

    Parameters
    ----------
    data : bytes
        The file's content (UTF-8 JSON).
    origin : str
        The file's path, for messages and for the suffix that names a
        non-JSON format (keyword-only).
    name : str, default ""
        The game's label when the file has no ``"name"`` (keyword-only).

    Returns
    -------
    ZeroSumLQGame

    Raises
    ------
    GameFileError
        Not UTF-8, empty, not JSON (a YAML, TOML ... file is named as such),
        or malformed.
    InvalidGameError
        The matrices fail validation.
    """
    suffix = Path(origin).suffix.lower()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise GameFileError(
            f"{origin!r} is not a JSON game file (it is not UTF-8 text): lqverify reads only "
            "JSON game files; for .npz, .mat or other formats load the arrays yourself and pass "
            "them to ZeroSumLQGame(A=..., B=..., ...), then save_game() writes the JSON") from None
    if not text.strip():
        raise GameFileError(f"game file {origin!r} is empty")
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        other = _OTHER_FORMATS.get(suffix)
        looks_other = suffix != ".json" and not text.lstrip().startswith(("{", "["))
        if other is not None or looks_other:
            kind = f"a {other} file" if other else "not JSON"
            raise GameFileError(
                f"{origin!r} is {kind}: lqverify reads only JSON game files (an object "
                'with keys "A", "B", "C", "Q", "Ru", "Rv"); load the matrices yourself, pass '
                "them to ZeroSumLQGame(A=..., B=..., ...) and save_game() writes the JSON"
            ) from None
        raise GameFileError(
            f"game file {origin!r} is not valid JSON: {exc.msg} at line "
            f"{exc.lineno} column {exc.colno}"
        ) from None
    return game_from_dict(obj, name=name)


def save_game(
    game: ZeroSumLQGame, path: str | os.PathLike[str], *, overwrite: bool = False
) -> Path:
    """Write ``game`` as JSON to ``path``.

    Refuses to replace an existing file unless ``overwrite=True``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    path : str or os.PathLike
        The file to write; its folder must exist.
    overwrite : bool, default False
        Replace an existing file (keyword-only).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is false.
    FileNotFoundError
        If the folder of ``path`` does not exist (none is created).
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{str(path)!r} exists; pass overwrite=True to replace it")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"cannot write {str(path)!r}: directory {str(path.parent)!r} "
                                "does not exist (save_game creates no folders)")
    path.write_text(dumps_game(game), encoding="utf-8")
    return path
