"""Tables on disk: Parquet for tools, CSV for people, each written atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pandas as pd


def write_table(table: pd.DataFrame, stem: Path) -> None:
    """`stem`.parquet and `stem`.csv, each renamed into place once complete."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    for suffix, write in ((".parquet", lambda p: table.to_parquet(p, index=False)), (".csv", lambda p: table.to_csv(p, index=False))):
        fd, tmp = tempfile.mkstemp(prefix=f".{stem.name}{suffix}.", dir=stem.parent)
        os.close(fd)
        try:
            write(tmp)
            os.replace(tmp, stem.with_suffix(suffix))
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
