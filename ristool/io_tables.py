"""Reading the tables ristool writes (metrics, rewards, aggregated results), with one error for a damaged file."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ristool.errors import RistoolError


def read_table(path: Path) -> pd.DataFrame:
    """A .parquet or .csv table; a damaged one is a `RistoolError` naming the file."""
    try:
        return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except Exception as error:  # pyarrow and pandas raise many types for a damaged file
        raise RistoolError(f"{path}: unreadable table ({' '.join(str(error).split())[:100]})") from None
