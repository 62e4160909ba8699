#!/usr/bin/env bash
# Measure every HDR encoding on one test image (luminance 1e-6..1e8 cd/m², the visible
# gamut) and write the table of docs/formats.md.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p candela-image --example format_table
table=$(target/release/examples/format_table)
{
    sed -n '1,/^<!-- table -->$/p' docs/formats.md
    echo "$table"
    echo
    echo "Measured on $(date -u +%Y-%m-%d) with $(nproc) CPUs by \`bench/formats.sh\`."
    sed -n '/^<!-- end table -->$/,$p' docs/formats.md
} > docs/formats.md.new
mv docs/formats.md.new docs/formats.md
echo "$table"
