"""An independent reader of a report's PDF figures (pypdf), for tests/report.rs.

    python read_pdf.py PLOTS_DIR

For every `X.pdf` beside `X.svg`: one page, its size in points and the SVG's in pixels; every font
the page uses embedded (a FontFile, FontFile2 or FontFile3 in its descriptor, or a Type 3 font,
which is drawn by the file itself), and which; and whether each of the SVG's `<text>` strings is in
the page's extracted text. Prints one JSON object: {file: {"fonts": [...], "embedded": bool,
"size_pt": [w, h], "svg_px": [w, h], "missing_text": [...]}}.
"""

import json
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from pypdf import PdfReader

SVG = "{http://www.w3.org/2000/svg}"


def fonts_of(page):
    """(name, embedded) of every font the page's resources name, descendants included."""
    found = []
    resources = page.get("/Resources") or {}
    fonts = resources.get("/Font") or {}
    for ref in fonts.values():
        font = ref.get_object()
        subtype = font.get("/Subtype")
        if subtype == "/Type3":
            found.append((str(font.get("/Name", "Type3")), True))
            continue
        parts = [font]
        for d in font.get("/DescendantFonts") or []:
            parts.append(d.get_object())
        embedded = False
        for part in parts:
            desc = part.get("/FontDescriptor")
            if desc is None:
                continue
            desc = desc.get_object()
            if any(k in desc for k in ("/FontFile", "/FontFile2", "/FontFile3")):
                embedded = True
        found.append((str(font.get("/BaseFont")), embedded))
    return found


def main(plots):
    out = {}
    for pdf in sorted(Path(plots).glob("*.pdf")):
        svg = ET.parse(pdf.with_suffix(".svg")).getroot()
        reader = PdfReader(pdf)
        assert len(reader.pages) == 1, f"{pdf.name}: {len(reader.pages)} pages"
        page = reader.pages[0]
        fonts = fonts_of(page)
        # Extracted text loses spaces between separately placed strings: compare without them.
        text = re.sub(r"\s+", "", page.extract_text())
        texts = [t.text.strip() for t in svg.iter(SVG + "text") if t.text and t.text.strip()]
        missing = [t for t in texts if re.sub(r"\s+", "", t) not in text]
        box = page.mediabox
        out[pdf.name] = {
            "fonts": sorted({name for name, _ in fonts}),
            "embedded": bool(fonts) and all(e for _, e in fonts),
            "size_pt": [float(box.width), float(box.height)],
            "svg_px": [float(svg.get("width")), float(svg.get("height"))],
            "texts": len(texts),
            "missing_text": missing,
        }
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
