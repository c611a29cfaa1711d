"""CSV tables with unit-suffixed columns, rewritten atomically after every finished day."""

from __future__ import annotations

from pathlib import Path


def write_csv(path: Path, rows: list[dict], columns: list[str] | None = None) -> None:
    import pandas as pd

    path.parent.mkdir(parents=True, exist_ok=True)
    df = pd.DataFrame(rows, columns=columns)
    tmp = path.with_name(path.name + ".tmp")
    df.to_csv(tmp, index=False, float_format="%.10g")
    tmp.replace(path)


def read_csv_rows(path: Path) -> list[dict]:
    import pandas as pd

    if not path.exists():
        return []
    return pd.read_csv(path).to_dict("records")
