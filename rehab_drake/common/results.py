"""A run's logged signals as named numpy arrays, saved to and loaded from ``.npz``.

Files are written atomically: into a temporary file beside the target, then renamed over it
(``os.replace``), so a crash or Ctrl-C never leaves a half-written file, and a reader sees
the old file or the new one. A run that was interrupted saves what it logged with
``meta["incomplete"] = True`` (``Results.incomplete``).
"""

import os
import tempfile
from pathlib import Path

import numpy as np


def _Umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class Results(dict):
    """Named numpy arrays of one run (a dict of str -> np.ndarray), with ``.npz`` I/O.

    Keys may be read as attributes (``results.phase``). ``meta`` holds scalars and strings
    describing the run (saved alongside the arrays); ``meta["incomplete"]`` is True for the
    results of an interrupted run.
    """

    def __init__(self, arrays=None, meta=None):
        super().__init__()
        self.meta = dict(meta or {})
        for key, value in (arrays or {}).items():
            self[key] = value

    def __setitem__(self, key, value):
        if not isinstance(key, str) or not key.isidentifier():
            raise ValueError(f"result names must be identifiers, got {key!r}")
        if key.startswith("meta__"):  # the file keeps the meta entries under this prefix
            raise ValueError(f"result names must not start with 'meta__', got {key!r}")
        super().__setitem__(key, np.asarray(value))

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def incomplete(self) -> bool:
        """True for the results of an interrupted run (``meta["incomplete"]``)."""
        return bool(self.meta.get("incomplete", False))

    def save(self, path) -> Path:
        """Writes every array and the meta entries (prefixed ``meta__``) to ``path``,
        atomically (a temporary file in the same folder, then ``os.replace``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {f"meta__{k}": np.asarray(v) for k, v in self.meta.items()}
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez_compressed(f, **dict(self), **meta)
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, 0o666 & ~_Umask())  # as an ordinary new file (mkstemp's is 0600)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        return path

    @classmethod
    def load(cls, path) -> "Results":
        with np.load(Path(path), allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files if not k.startswith("meta__")}
            meta = {k[6:]: data[k].item() for k in data.files if k.startswith("meta__")}
        return cls(arrays, meta)

    @classmethod
    def FromParts(cls, parts: dict, meta=None) -> "Results":
        """Several runs of one experiment (``{name: Results}``, e.g. the band's ``high`` and
        ``low``) as one Results: run ``name``'s arrays and meta entries under
        ``"<name>__<key>"``, ``meta["parts"]`` listing the names in order (``Parts`` takes
        them apart). Part names are identifiers without a double underscore. ``meta``
        (optional) holds entries of the whole."""
        for name in parts:
            if not name.isidentifier() or "__" in name or name == "meta":
                raise ValueError(
                    f"part names must be identifiers without '__', other than 'meta', got {name!r}"
                )
        arrays = {f"{name}__{k}": v for name, r in parts.items() for k, v in r.items()}
        entries = {f"{name}__{k}": v for name, r in parts.items() for k, v in r.meta.items()}
        entries.update(meta or {})
        entries["parts"] = ",".join(parts)  # last: a meta entry cannot change the part list
        return cls(arrays, entries)

    def Parts(self) -> dict:
        """The runs ``{name: Results}`` that ``FromParts`` joined (also after ``load``);
        ``{}`` for the results of a single run."""
        names = [n for n in str(self.meta.get("parts", "")).split(",") if n]
        parts = {}
        for name in names:
            prefix = f"{name}__"
            part = parts[name] = Results()
            for k, v in self.items():
                if k.startswith(prefix):
                    part[k[len(prefix) :]] = v
            for k, v in self.meta.items():
                if k.startswith(prefix):
                    part.meta[k[len(prefix) :]] = v
        return parts

    def has_nan(self) -> list:
        """Names of the float arrays holding a NaN or an infinity."""
        return [k for k, v in self.items() if v.dtype.kind == "f" and not np.all(np.isfinite(v))]
