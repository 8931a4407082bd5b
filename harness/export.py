"""``./vtopa export DIR --format csv|parquet|netcdf``: a campaign's results
(:func:`harness.api.load`) as one file for other tools.

csv and parquet hold the DataFrame (one row per run and UE, or per run with
``--per run``); netcdf holds :func:`harness.api.to_xarray`'s Dataset, indexed
by the sweep's dimensions.  The file is written to a temporary name and
renamed, so it is complete or absent.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import pandas as pd

from .api import ResultsError, load, to_xarray
from .atomic import current_umask

FORMATS = {"csv": ".csv", "parquet": ".parquet", "netcdf": ".nc"}
#: What each format needs beyond pandas, and how to get it.
NEEDS = {"parquet": ("pyarrow", "pip install pyarrow"),
         "netcdf": ("xarray", "pip install xarray scipy")}


def _check_engine(fmt: str) -> None:
    """An ImportError naming the package and the pip command, before any work."""
    if fmt not in NEEDS:
        return
    module, fix = NEEDS[fmt]
    try:
        __import__(module)
        if fmt == "netcdf":
            __import__("scipy.io")
    except ImportError:
        raise ImportError(f"--format {fmt} needs {module}: {fix} (both are in requirements.txt)") from None


def _netcdf_ready(df: pd.DataFrame):
    """The Dataset with text variables as fixed-width strings (netCDF-3 has no objects)."""
    ds = to_xarray(df)
    for name in list(ds.variables):
        if ds[name].dtype == object:
            ds[name] = ds[name].fillna("").astype(str)
    return ds


def export(results_dir: str | Path, fmt: str, output: str | Path | None = None, per: str = "ue") -> Path:
    """Write the results of ``results_dir`` as ``fmt``; the path written.
    Default output: DIR/export/results-PER.EXT."""
    if fmt not in FORMATS:
        raise ValueError(f"--format {fmt}: choose one of {', '.join(FORMATS)}")
    _check_engine(fmt)
    df = load(results_dir, per=per)
    out = Path(output) if output else Path(results_dir) / "export" / f"results-{per}{FORMATS[fmt]}"
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=out.name + ".", suffix=".tmp", dir=out.parent)
    os.close(fd)
    try:
        if fmt == "csv":
            df.to_csv(tmp, index=False)
        elif fmt == "parquet":
            df.to_parquet(tmp, index=False)
        else:
            _netcdf_ready(df).to_netcdf(tmp, engine="scipy")
        os.chmod(tmp, 0o666 & ~current_umask())
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out



def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="./vtopa export", description=__doc__.split("\n\n")[0])
    ap.add_argument("results", metavar="DIR", help="a campaign's results directory, e.g. results/paper-porto")
    ap.add_argument("--format", "-f", choices=sorted(FORMATS), default="csv",
                    help="csv, parquet (needs pyarrow) or netcdf (needs xarray and scipy); default csv")
    ap.add_argument("-o", "--output", metavar="FILE", help="the file to write (default: DIR/export/results-PER.EXT)")
    ap.add_argument("--per", choices=["ue", "run"], default="ue",
                    help="one row per run and UE (default) or one row per run")
    args = ap.parse_args(argv)
    try:
        out = export(args.results, args.format, args.output, args.per)
    except (ResultsError, ValueError, ImportError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
