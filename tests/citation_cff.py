#!/usr/bin/env python3
"""Validates a CITATION.cff against the Citation File Format's JSON Schema: the file is read
with PyYAML and checked with `jsonschema` (the schema's own draft, with the format checks
that `jsonschema` can make). Prints each error with its place in the file and exits 1 when
the file is invalid, 0 when it is valid.

    python3 tests/citation_cff.py CITATION.cff tests/schemas/citation-cff-1.2.0.json
"""

import json
import sys

import jsonschema
import yaml


class Loader(yaml.SafeLoader):
    """YAML as the CFF tools read it: a date stays the string the schema's `date` pattern
    checks, instead of becoming a `datetime.date`."""


Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:timestamp"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}


def place(error):
    return "/".join(str(p) for p in error.absolute_path) or "(the document)"


def main(argv):
    if len(argv) != 3:
        sys.exit(f"usage: {argv[0]} CITATION.cff SCHEMA.json")
    cff_path, schema_path = argv[1], argv[2]
    with open(schema_path, encoding="utf-8") as f:
        schema = json.load(f)
    validator_class = jsonschema.validators.validator_for(schema)
    validator_class.check_schema(schema)
    with open(cff_path, encoding="utf-8") as f:
        try:
            document = yaml.load(f, Loader=Loader)
        except yaml.YAMLError as e:
            print(f"{cff_path}: not YAML: {e}")
            return 1
    validator = validator_class(schema, format_checker=validator_class.FORMAT_CHECKER)
    errors = sorted(validator.iter_errors(document), key=lambda e: (place(e), e.message))
    for error in errors:
        print(f"{cff_path}: {place(error)}: {error.message}")
    schema_id = schema.get("$id", schema_path)
    if errors:
        print(f"{cff_path}: invalid against {schema_id} ({len(errors)} errors)")
        return 1
    print(f"{cff_path}: valid against {schema_id}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
