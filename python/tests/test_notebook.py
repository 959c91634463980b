"""examples/quickstart.ipynb runs from top to bottom (nbclient, a fresh kernel), so that it
cannot rot."""

import nbformat
from nbclient import NotebookClient


def test_the_quickstart_notebook_runs(root):
    path = root / "examples" / "quickstart.ipynb"
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    client.execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs), "the success curve is drawn"
    text = "".join(o.get("text", "") for o in outputs)
    assert "exact McNemar p" in text
