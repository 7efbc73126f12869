"""Execute a notebook (nbclient) and save its figures as PNG files, so that
CI runs it and a person can look at what it drew.

    python scripts/notebook.py examples/basins.ipynb OUT_DIR
"""

import base64
import sys
from pathlib import Path

import nbclient
import nbformat


def main(notebook: str, out: str) -> None:
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    nb = nbformat.read(notebook, as_version=4)
    nbclient.NotebookClient(nb, timeout=900, kernel_name="python3").execute(
        cwd=str(Path(notebook).parent)
    )
    nbformat.write(nb, out_dir / Path(notebook).name)
    figures = 0
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            png = output.get("data", {}).get("image/png")
            if png:
                figures += 1
                (out_dir / f"figure-{figures}.png").write_bytes(base64.b64decode(png))
    print(f"{notebook}: executed, {figures} figures in {out_dir}")
    if figures == 0:
        sys.exit(f"{notebook} drew no figure")


if __name__ == "__main__":
    main(*sys.argv[1:])
