"""Names that come from file content, cleaned once: as text for every writer, and as file names.

A scenario's or mission's ``name``, a variant's label and a description are free text. Two
uses need them clean:

* **Text** (:func:`clean_text`): the configs clean their names when they are made, so every
  writer after them (KML and its XML, JSON, CSV, Markdown, figure titles, the terminal) gets
  text it can hold: control characters (C0, DEL, C1), lone surrogates and the
  non-characters U+FFFE / U+FFFF, none of which XML 1.0 allows, become U+FFFD. A name that
  has none of them is left as it is, so the digests of valid scenarios do not move.
* **File names** (:func:`file_name`, :func:`default_out`): a default output folder is
  ``out/<name>``; the name becomes one plain path component, so no name (``/``, ``..``,
  ``\\``, NUL, Unicode look-alikes of the slash or the dot, hundreds of bytes) leads outside
  ``out/``. Only a ``--out`` the user gives writes elsewhere.
"""

from __future__ import annotations

import hashlib
import re
import unicodedata
from pathlib import Path

from hmapsearch.errors import HmapsearchError

#: The folder of the default outputs (``out/<name>``), relative to the working folder.
DEFAULT_ROOT = Path("out")
#: The most characters (ASCII, so bytes) of a cleaned file name; file systems allow 255 bytes.
MAX_FILE_NAME = 120
REPLACEMENT = "\ufffd"

_NOT_FILE_CHAR = re.compile(r"[^A-Za-z0-9._=-]+")
_WINDOWS_DEVICES = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(10)),
                    *(f"LPT{i}" for i in range(10))}


def _bad_char(ch: str, keep: str) -> bool:
    if ch in keep:
        return False
    return unicodedata.category(ch) in ("Cc", "Cs") or ch in "\ufffe\uffff"


def clean_text(text: str, *, keep: str = "") -> str:
    """``text`` with every character no writer can hold (control characters, lone surrogates,
    U+FFFE, U+FFFF; except those in ``keep``, e.g. ``"\\n\\t"``) replaced by U+FFFD.

    Example: ``clean_text("a\\x01b") == "a\\ufffdb"``; ``clean_text("hiker") == "hiker"``.
    """
    if not isinstance(text, str):
        return text
    if all(ch.isprintable() or ch in keep for ch in text):  # the common case, fast
        return text
    return "".join(REPLACEMENT if _bad_char(ch, keep) else ch for ch in text)


def clean_name(text: str, key: str = "name") -> str:
    """:func:`clean_text` of a scenario's or mission's name, refused in one line when it is
    empty or blank (it names the output folder, ``out/<name>/...``)."""
    if not str(text).strip():  # blank before cleaning: a tab would be U+FFFD after it
        raise HmapsearchError(f"{key} must be a non-empty string, got {text!r}")
    return clean_text(text)


def file_name(text: str, fallback: str = "unnamed") -> str:
    """``text`` as one plain file or folder name that stays where it is put.

    Compatibility forms are folded first (NFKC: fullwidth letters, digits, dots and slashes
    become ASCII); then every run of characters other than ASCII letters, digits and ``._=-``
    becomes ``_`` (so ``/``, ``\\``, NUL, control characters and look-alikes such as U+2215
    are gone), leading and trailing dots and underscores are stripped (no ``..``, no hidden
    file), a Windows device name (``CON``, ``NUL``, ...) gets a ``_``, and a name longer than
    :data:`MAX_FILE_NAME` is cut and tagged with a hash of the whole (distinct long names stay
    distinct). An empty result is ``fallback``.

    Example: ``file_name("ppp/1") == "ppp_1"``; ``file_name("/../../x") == "x"``.
    """
    folded = unicodedata.normalize("NFKC", clean_text(str(text)))
    name = _NOT_FILE_CHAR.sub("_", folded).strip("._")
    if len(name) > MAX_FILE_NAME:
        tag = hashlib.sha256(str(text).encode("utf-8", "surrogatepass")).hexdigest()[:10]
        name = f"{name[:MAX_FILE_NAME - 11].rstrip('._')}-{tag}"
    if name.split(".")[0].upper() in _WINDOWS_DEVICES:
        name = f"{name}_"
    return name or fallback


def default_out(*names: str | None) -> Path:
    """The default output folder ``out/<name>[/<name>...]``, each name a :func:`file_name`
    (``None`` and empty names are skipped).

    Example: ``default_out("table1", "ppp/1") == Path("out/table1/ppp_1")``.
    """
    parts = [file_name(n) for n in names if n]
    return DEFAULT_ROOT.joinpath(*parts)


def plain_file_name(text: object) -> bool:
    """Whether ``text`` (read from a file) names a file right inside a folder: a non-empty
    string that is its own :func:`file_name` (no separator, no ``..``, nothing to clean)."""
    return isinstance(text, str) and bool(text) and file_name(text, fallback="") == text
