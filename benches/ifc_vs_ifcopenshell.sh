#!/bin/sh
# Runner: makes a venv with ifcopenshell from PyPI (once), builds plumb, compares on the files.
set -e
cd "$(dirname "$0")/.."
VENV=${VENV:-target/ifcopenshell-venv}
[ -x "$VENV/bin/python" ] || { python3 -m venv "$VENV" && "$VENV/bin/pip" install -q ifcopenshell numpy; }
cargo build --release -q
D=/work/shared/data
[ $# -gt 0 ] || set -- $D/ifc/AC20-FZK-Haus.ifc $D/ifc/Duplex_A_20110907.ifc $D/ifc/IfcOpenHouse.ifc \
    $D/ifc/IfcOpenHouse_2014.ifc $D/ifc/revit-columns-beams.ifc $D/pairs/road/road.ifc
exec "$VENV/bin/python" benches/ifc_vs_ifcopenshell.py target/release/plumb "$@"
