"""Reading the archives and XML documents a user gives: FMUs, SSP packages, their XML.

Every zip archive a command reads (an FMU of a scenario, an SSP package, the FMUs inside
it) goes through :func:`open_archive`, which checks the whole central directory before
a byte is written or inflated:

* member names: no absolute path, no ``..`` or ``.`` component, no empty component, no
  drive letter, colon or backslash, no control character or character XML 1.0 cannot
  hold, at most :data:`MAX_NAME_CHARS` characters; no name given twice (also when only
  the letter case differs), no name that is both a file and a folder;
* member kinds: regular files and folders only (no symbolic link, device or pipe), not
  encrypted, stored or compressed with a method the standard library reads;
* sizes: at most :data:`MAX_MEMBERS` members, :data:`MAX_MEMBER_BYTES` per member and
  :data:`MAX_TOTAL_BYTES` in all once inflated, and no member above
  :data:`RATIO_FLOOR_BYTES` that inflates more than :data:`MAX_RATIO` times its
  compressed size (a zip bomb).

The sizes are counted again while inflating (:func:`copy_member`, :func:`read_member`):
a member that inflates beyond what its header declares is refused there. Archives are
extracted only into a private temporary folder of the process (:func:`extract`), never
beside the archive. XML (:func:`parse_xml`) is read from a stream up to a size limit
(:data:`MAX_XML_BYTES`, :data:`MAX_MODEL_DESCRIPTION_BYTES`) and at most
:data:`MAX_XML_ELEMENTS` elements; a DOCTYPE (hence any entity declaration, the
"billion laughs") is refused before the parser reads past it.

Every refusal is a :class:`~orchestrator.errors.UserError` of one line naming the file,
the member and the limit. The limits are module attributes (tests lower them).
"""

from __future__ import annotations

import lzma
import re
import shutil
import stat
import tempfile
import unicodedata
import zipfile
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any
from xml.etree import ElementTree as ET
from xml.parsers import expat

from orchestrator.errors import UserError

#: Members of one archive.
MAX_MEMBERS = 10_000
#: Inflated size of one member [bytes] (1 GiB).
MAX_MEMBER_BYTES = 1 << 30
#: Inflated size of all members of one archive [bytes] (2 GiB).
MAX_TOTAL_BYTES = 2 << 30
#: Inflated / compressed size of a member larger than :data:`RATIO_FLOOR_BYTES`
#: (deflate reaches about 1000 on zeros; binaries and XML stay far below 100).
MAX_RATIO = 100
#: Members up to this inflated size [bytes] are not held to :data:`MAX_RATIO` (1 MiB).
RATIO_FLOOR_BYTES = 1 << 20
#: Characters of a member name.
MAX_NAME_CHARS = 1024
#: Size of an SSP document (``.ssd``, ``.ssv``, ``.ssm``) [bytes] (16 MiB).
MAX_XML_BYTES = 16 << 20
#: Size of an FMU's ``modelDescription.xml`` [bytes] (64 MiB).
MAX_MODEL_DESCRIPTION_BYTES = 64 << 20
#: Elements of one XML document.
MAX_XML_ELEMENTS = 1_000_000

#: Bytes read at a time while inflating or parsing.
CHUNK_BYTES = 1 << 16
#: Compression methods read (the standard library's).
_METHODS = {
    zipfile.ZIP_STORED: "stored",
    zipfile.ZIP_DEFLATED: "deflate",
    zipfile.ZIP_BZIP2: "bzip2",
    zipfile.ZIP_LZMA: "lzma",
}
#: What reading a broken archive raises (zipfile, zlib, bz2, lzma, the file system).
ZIP_ERRORS = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    zlib.error,
    lzma.LZMAError,
    OSError,
    EOFError,
    ValueError,
    NotImplementedError,
    RuntimeError,
)
_DRIVE = re.compile(r"^[A-Za-z]:")
FMU_EXPECTED = "expected an FMI 2.0 co-simulation FMU (a zip archive with modelDescription.xml)"


def _mib(n: int) -> str:
    return f"{n / 2**20:,.6g} MiB"


def _shown(name: str, n: int = 120) -> str:
    text = ascii(name) if not name.isprintable() else repr(name)
    return text if len(text) <= n else text[: n - 4] + "...'"


def xml_char_problem(text: str) -> str | None:
    """Why ``text`` cannot be written into an XML 1.0 document, or None.

    XML 1.0 holds tab, line feed, carriage return and the characters from U+0020 on,
    except the surrogates, U+FFFE and U+FFFF.
    """
    for c in text:
        o = ord(c)
        if c in "\t\n\r" or 0x20 <= o <= 0xD7FF or 0xE000 <= o <= 0xFFFD or o >= 0x10000:
            continue
        return f"holds the character U+{o:04X}, which XML 1.0 cannot hold"
    return None


def name_problem(name: str, *, path: bool = False) -> str | None:
    """Why ``name`` cannot name a file (a zip member with ``path``, else one folder or
    file name: no ``/``), or None.

    Refused: an empty name, more than :data:`MAX_NAME_CHARS` characters, a control or
    format character or one XML 1.0 cannot hold, a backslash, a colon or drive letter, a
    leading ``/``, an empty, ``.`` or ``..`` component.
    """
    if not name:
        return "is empty"
    if len(name) > MAX_NAME_CHARS:
        return f"is longer than {MAX_NAME_CHARS} characters"
    for c in name:
        if unicodedata.category(c) in ("Cc", "Cf", "Cs", "Zl", "Zp") or xml_char_problem(c):
            return f"holds the control character U+{ord(c):04X}"
    if "\\" in name:
        return "holds a backslash (folders are separated by /)"
    if _DRIVE.match(name) or ":" in name:
        return "holds a drive letter or a colon"
    if name.startswith("/"):
        return "is an absolute path"
    if not path and "/" in name:
        return "holds a /"
    parts = name[:-1].split("/") if name.endswith("/") else name.split("/")
    for part in parts:
        if part in ("", ".", ".."):
            return f"has a {part!r} component" if part else "has an empty component"
    return None


@contextmanager
def open_archive(
    path: str | Path, *, what: str = "a zip archive", expected: str = ""
) -> Iterator[zipfile.ZipFile]:
    """The zip archive ``path``, its members checked (:func:`check_members`).

    ``what`` names the expected kind in the message of a file that is no zip archive
    ("not an FMU (not a zip archive: ...)"), ``expected`` is appended to it.

    Raises
    ------
    UserError
        Not a zip archive, or a member refused (one line: the file, the member, why).
    """
    try:
        zf = zipfile.ZipFile(path)
    except ZIP_ERRORS as exc:
        tail = f"; {expected}" if expected else ""
        raise UserError(f"{path}: not {what} (not a zip archive: {_one_line(exc)}){tail}") from None
    with zf:
        check_members(zf, path)
        yield zf


def check_members(zf: zipfile.ZipFile, source: str | Path) -> list[zipfile.ZipInfo]:
    """Check every member of ``zf`` (names, kinds, sizes; see the module docstring).

    Returns the members. Raises :class:`UserError` at the first member refused.
    """
    infos = zf.infolist()
    if len(infos) > MAX_MEMBERS:
        raise UserError(
            f"{source}: {len(infos):,} members, above the limit of {MAX_MEMBERS:,} (MAX_MEMBERS)"
        )
    seen: set[str] = set()
    files: set[str] = set()
    folders: set[str] = set()
    total = 0
    for info in infos:
        name = info.filename
        where = f"{source}: member {_shown(name)}"
        why = name_problem(name, path=True)
        if why:
            raise UserError(f"{where}: the name {why}")
        key = name.rstrip("/").casefold()
        if key in seen:
            raise UserError(f"{where}: the name is given twice (letter case aside)")
        seen.add(key)
        parts = key.split("/")
        folders.update("/".join(parts[:i]) for i in range(1, len(parts)))
        if not info.is_dir():
            files.add(key)
        kind = stat.S_IFMT(info.external_attr >> 16)
        if kind == stat.S_IFLNK:
            raise UserError(f"{where}: is a symbolic link (links are not extracted)")
        if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
            raise UserError(f"{where}: is not a regular file or folder")
        if info.flag_bits & 0x1:
            raise UserError(f"{where}: is encrypted")
        if info.compress_type not in _METHODS:
            raise UserError(
                f"{where}: compression method {info.compress_type} is not supported "
                f"({', '.join(_METHODS.values())})"
            )
        size = info.file_size
        if size > MAX_MEMBER_BYTES:
            raise UserError(
                f"{where}: inflates to {_mib(size)}, above the limit of "
                f"{_mib(MAX_MEMBER_BYTES)} per member (MAX_MEMBER_BYTES)"
            )
        if size > RATIO_FLOOR_BYTES and size > MAX_RATIO * max(info.compress_size, 1):
            raise UserError(
                f"{where}: inflates {size / max(info.compress_size, 1):,.0f} times "
                f"({info.compress_size:,} to {size:,} bytes), above the limit of "
                f"{MAX_RATIO} times (MAX_RATIO; a zip bomb?)"
            )
        total += size
        if total > MAX_TOTAL_BYTES:
            raise UserError(
                f"{where}: the members up to this one inflate to {_mib(total)}, above the "
                f"limit of {_mib(MAX_TOTAL_BYTES)} per archive (MAX_TOTAL_BYTES)"
            )
    clash = files & folders
    if clash:
        name = sorted(clash)[0]
        raise UserError(f"{source}: member {_shown(name)}: is both a file and a folder")
    return infos


def _info(zf: zipfile.ZipFile, member: str | zipfile.ZipInfo) -> zipfile.ZipInfo:
    return member if isinstance(member, zipfile.ZipInfo) else zf.getinfo(member)


def iter_member(
    zf: zipfile.ZipFile,
    member: str | zipfile.ZipInfo,
    source: str | Path,
    limit: int,
    limit_name: str = "",
) -> Iterator[bytes]:
    """The inflated bytes of ``member`` in chunks, at most ``limit`` bytes (named
    ``limit_name`` in the message) and at most the size its header declares (else
    :class:`UserError`, one line)."""
    info = _info(zf, member)
    where = f"{source}: member {_shown(info.filename)}"
    named = f" ({limit_name})" if limit_name else ""
    if info.file_size > limit:
        raise UserError(
            f"{where}: {_mib(info.file_size)}, above the limit of {_mib(limit)}{named} for "
            "this file"
        )
    bound = min(limit, info.file_size)
    n = 0
    try:
        with zf.open(info) as f:
            while True:
                chunk = f.read(CHUNK_BYTES)
                if not chunk:
                    return
                n += len(chunk)
                if n > bound:
                    raise UserError(
                        f"{where}: inflates beyond {bound:,} bytes (its declared size or the "
                        f"limit of {_mib(limit)}{named})"
                    )
                yield chunk
    except UserError:
        raise
    except ZIP_ERRORS as exc:
        raise UserError(f"{where}: cannot be read: {_one_line(exc)}") from None


def read_member(
    zf: zipfile.ZipFile, member: str | zipfile.ZipInfo, source: str | Path, limit: int
) -> bytes:
    """The inflated bytes of ``member``, at most ``limit`` (see :func:`iter_member`)."""
    return b"".join(iter_member(zf, member, source, limit))


def copy_member(
    zf: zipfile.ZipFile, member: str | zipfile.ZipInfo, source: str | Path, target: Path
) -> None:
    """Inflate ``member`` into the new file ``target`` (never an existing one), in
    chunks, at most :data:`MAX_MEMBER_BYTES`."""
    with open(target, "xb") as out:
        for chunk in iter_member(zf, member, source, MAX_MEMBER_BYTES, "MAX_MEMBER_BYTES"):
            out.write(chunk)


def private_dir(prefix: str = "awe-cosim-") -> Path:
    """A new folder in the temporary directory only this user can read (mode 0700)."""
    return Path(tempfile.mkdtemp(prefix=prefix))


def extract(
    path: str | Path, *, what: str = "a zip archive", expected: str = "", prefix: str = "awe-cosim-"
) -> Path:
    """Extract the archive ``path`` into a new private temporary folder; return it.

    Every member is checked before anything is written (:func:`check_members`) and the
    sizes are counted while inflating. The caller removes the folder.

    Raises
    ------
    UserError
        The archive or a member refused (the folder is removed).
    """
    dest = private_dir(prefix)
    try:
        with open_archive(path, what=what, expected=expected) as zf:
            # each member inflates to at most its declared size (iter_member), whose sum
            # check_members bounded
            for info in zf.infolist():
                target = dest.joinpath(*info.filename.rstrip("/").split("/"))
                try:
                    if info.is_dir():
                        target.mkdir(parents=True, exist_ok=True)
                        continue
                    target.parent.mkdir(parents=True, exist_ok=True)
                    copy_member(zf, info, path, target)
                except OSError as exc:
                    raise UserError(
                        f"{path}: member {_shown(info.filename)}: cannot be extracted "
                        f"into the temporary directory: {_one_line(exc)}"
                    ) from None
    except BaseException:
        shutil.rmtree(dest, ignore_errors=True)
        raise
    return dest


# ------------------------------------------------------------------------------ XML
class _Refused(Exception):
    """Raised inside a parser's handler: the document is refused (message: why)."""


class _RootSeen(Exception):
    """Raised by the prolog scan at the root element: no DOCTYPE came before it."""


class _Builder(ET.TreeBuilder):
    """A tree builder that counts its elements."""

    def __init__(self, max_elements: int, tree: bool):
        super().__init__()
        self.max_elements, self.tree, self.count, self.root_tag = max_elements, tree, 0, None

    def start(self, tag: str, attrs: dict[str, str]) -> Any:
        self.count += 1
        if self.count > self.max_elements:
            raise _Refused(f"more than {self.max_elements:,} elements (MAX_XML_ELEMENTS)")
        if self.root_tag is None:
            self.root_tag = tag
        return super().start(tag, attrs) if self.tree else None

    def end(self, tag: str) -> Any:
        return super().end(tag) if self.tree else None

    def data(self, data: str) -> None:
        if self.tree:
            super().data(data)

    def close(self) -> Any:
        return super().close() if self.tree else None


def _refuse_doctype(*_: Any) -> None:
    raise _Refused("a DOCTYPE declaration (DTDs and entities are not accepted)")


def _root_seen(*_: Any) -> None:
    raise _RootSeen


def parse_xml(
    data: bytes | IO[bytes],
    source: str,
    *,
    limit: int | None = None,
    tree: bool = True,
) -> ET.Element | str:
    """Parse an XML document from ``data`` (bytes or a binary stream, read in chunks).

    A DOCTYPE is refused where it starts, before the parser reads on (the document has
    no entity but the five predefined ones); at most ``limit`` bytes (default
    :data:`MAX_XML_BYTES`) and :data:`MAX_XML_ELEMENTS` elements are read.

    Returns the root element, or with ``tree=False`` only the root's tag (the document
    checked, no tree built).

    Raises
    ------
    UserError
        ``source: invalid XML: ...``, ``source: ... refused`` or above a limit (one line).
    """
    limit = MAX_XML_BYTES if limit is None else limit
    stream: Any = data
    if isinstance(data, bytes | bytearray):
        if len(data) > limit:
            raise UserError(f"{source}: {_mib(len(data))}, above the limit of {_mib(limit)}")
        stream = _BytesChunks(bytes(data))
    # the prolog is scanned by expat itself (a handler's exception stops it at once),
    # the document by ElementTree's parser once the root element started
    scan = expat.ParserCreate()
    scan.StartDoctypeDeclHandler = _refuse_doctype
    scan.EntityDeclHandler = _refuse_doctype
    scan.StartElementHandler = _root_seen
    builder = _Builder(MAX_XML_ELEMENTS, tree)
    parser = ET.XMLParser(target=builder)
    prolog, n = True, 0
    try:
        while True:
            chunk = stream.read(CHUNK_BYTES)
            if not chunk:
                break
            n += len(chunk)
            if n > limit:
                raise UserError(f"{source}: larger than the limit of {_mib(limit)}")
            if prolog:
                try:
                    scan.Parse(chunk, False)
                except _RootSeen:
                    prolog = False
            parser.feed(chunk)
        root = parser.close()
    except _Refused as exc:
        raise UserError(f"{source}: refused: {exc}") from None
    except (ET.ParseError, expat.ExpatError) as exc:
        raise UserError(f"{source}: invalid XML: {_one_line(exc)}") from None
    except UserError:
        raise
    except ZIP_ERRORS as exc:  # a stream from a broken archive member
        raise UserError(f"{source}: cannot be read: {_one_line(exc)}") from None
    return root if tree else str(builder.root_tag)


class _BytesChunks:
    def __init__(self, data: bytes):
        self.data, self.pos = data, 0

    def read(self, n: int) -> bytes:
        out = self.data[self.pos : self.pos + n]
        self.pos += len(out)
        return out


def parse_member(
    zf: zipfile.ZipFile,
    member: str,
    source: str | Path,
    *,
    limit: int | None = None,
    limit_name: str = "",
    label: str | None = None,
    tree: bool = True,
) -> Any:
    """:func:`parse_xml` of the archive member ``member`` (streamed, bounded by ``limit``
    [bytes], default :data:`MAX_XML_BYTES`); messages begin with ``label`` (default
    ``source: member``) and name the limit ``limit_name``."""
    if limit is None:
        limit, limit_name = MAX_XML_BYTES, "MAX_XML_BYTES"
    label = f"{source}: {member}" if label is None else label
    chunks = _Chunks(iter_member(zf, member, source, limit, limit_name))
    return parse_xml(chunks, label, limit=limit, tree=tree)


class _Chunks:
    def __init__(self, chunks: Iterator[bytes]):
        self.chunks = chunks

    def read(self, n: int) -> bytes:
        return next(self.chunks, b"")


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 300 else text[:297] + "..."


# ----------------------------------------------------------------------------- FMUs
MODEL_DESCRIPTION = "modelDescription.xml"


def check_fmu(path: str | Path) -> None:
    """Check that ``path`` is an FMU: a zip archive whose members pass
    :func:`check_members`, with a ``modelDescription.xml`` that is XML within
    :data:`MAX_MODEL_DESCRIPTION_BYTES`, without DOCTYPE, of root ``fmiModelDescription``.

    Raises
    ------
    UserError
        ``PATH: not an FMU (why); expected ...`` or a member refused (one line).
    """
    with open_archive(path, what="an FMU", expected=FMU_EXPECTED) as zf:
        if MODEL_DESCRIPTION not in zf.NameToInfo:
            raise UserError(f"{path}: not an FMU (no {MODEL_DESCRIPTION}); {FMU_EXPECTED}")
        root = parse_member(
            zf,
            MODEL_DESCRIPTION,
            path,
            limit=MAX_MODEL_DESCRIPTION_BYTES,
            limit_name="MAX_MODEL_DESCRIPTION_BYTES",
            tree=False,
        )
        if root != "fmiModelDescription":
            raise UserError(
                f"{path}: not an FMU (the root of {MODEL_DESCRIPTION} is {_shown(root)}, "
                f"not fmiModelDescription); {FMU_EXPECTED}"
            )


def fmu_problem(path: str | Path) -> str | None:
    """The one-line message of :func:`check_fmu`, or None for an FMU."""
    try:
        check_fmu(path)
    except UserError as exc:
        return str(exc)
    return None


def read_model_description(path: str | Path) -> Any:
    """fmpy's model description of the FMU ``path``, after :func:`check_fmu`.

    Raises
    ------
    UserError
        Not an FMU, a member refused, or a model description fmpy refuses (one line).
    """
    from fmpy import read_model_description as fmpy_read

    check_fmu(path)
    try:
        return fmpy_read(str(path))
    except Exception as exc:  # fmpy raises plain exceptions for broken descriptions
        raise UserError(f"{path}: {MODEL_DESCRIPTION}: {_one_line(exc)}") from None


__all__ = [
    "MAX_MEMBERS",
    "MAX_MEMBER_BYTES",
    "MAX_MODEL_DESCRIPTION_BYTES",
    "MAX_RATIO",
    "MAX_TOTAL_BYTES",
    "MAX_XML_BYTES",
    "MAX_XML_ELEMENTS",
    "check_fmu",
    "check_members",
    "copy_member",
    "extract",
    "fmu_problem",
    "name_problem",
    "open_archive",
    "parse_member",
    "parse_xml",
    "read_member",
    "read_model_description",
    "xml_char_problem",
]
