"""An independent check of trials.parquet: pyarrow reads it, and every column and value is
compared with the trials.csv that laservs' CSV sink wrote for the same campaign (parsed here with
Python's csv module, not with laservs). Prints a JSON report; exits non-zero on the first
difference.

usage: read_parquet.py TRIALS_PARQUET TRIALS_CSV
"""

import csv
import json
import sys

import pyarrow as pa
import pyarrow.parquet as pq


def fail(message):
    print(message, file=sys.stderr)
    sys.exit(1)


def main(parquet_path, csv_path):
    meta = pq.read_metadata(parquet_path)
    kv = {k.decode(): v.decode() for k, v in (meta.metadata or {}).items()}
    for key in ("laservs.identity", "laservs.schema", "laservs.columns", "laservs.row_groups"):
        if key not in kv:
            fail(f"no {key} metadata")
    columns_meta = json.loads(kv["laservs.columns"])
    table = pq.read_table(parquet_path)
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    if table.column_names != header:
        fail(f"columns {table.column_names} vs CSV header {header}")
    if [c["name"] for c in columns_meta] != header:
        fail("laservs.columns does not name every column in order")
    if table.num_rows != len(body):
        fail(f"{table.num_rows} rows vs {len(body)} CSV rows")
    types = {}
    for i, name in enumerate(header):
        field = table.schema.field(name)
        types[name] = str(field.type)
        values = table.column(name).to_pylist()
        for r, (v, cell) in enumerate(zip(values, (row[i] for row in body))):
            if name in ("point", "trial"):
                ok = field.type == pa.uint32() and v == int(cell)
            elif name == "converged":
                ok = field.type == pa.bool_() and v == (cell == "true")
            elif field.type == pa.string():
                ok = (v is None and cell == "") or v == cell
            elif field.type == pa.float64():
                # Both sides are the exact f64: the CSV holds its shortest round-trip text.
                ok = (v is None and cell == "") or (cell != "" and v == float(cell))
            else:
                fail(f"column {name}: unexpected type {field.type}")
            if not ok:
                fail(f"row {r}, column {name}: parquet {v!r} vs CSV {cell!r}")
    groups = json.loads(kv["laservs.row_groups"])
    if len(groups) != meta.num_row_groups:
        fail(f"{meta.num_row_groups} row groups, metadata lists {len(groups)}")
    print(json.dumps({
        "rows": table.num_rows,
        "columns": len(header),
        "row_groups": meta.num_row_groups,
        "types": types,
        "identity": json.loads(kv["laservs.identity"]),
        "compression": meta.row_group(0).column(0).compression,
    }))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
