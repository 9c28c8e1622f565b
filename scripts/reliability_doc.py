"""Refresh docs/reliability.md's DDS table from out/reliability.md (written by the fault
matrix tests during `bash scripts/test.sh`): python scripts/reliability_doc.py [out dir]."""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
doc = ROOT / "docs" / "reliability.md"
table = (Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "out") / "reliability.md"
text = doc.read_text()
head, rest = text.split("## Over DDS\n", 1)
tail = rest[rest.index("## Without DDS"):]
doc.write_text(f"{head}## Over DDS\n\n{table.read_text()}\n{tail}")
print(f"updated {doc} from {table}")
