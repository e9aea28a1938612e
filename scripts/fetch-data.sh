#!/usr/bin/env bash
# Fetches Lightbone's sample data from Debian packages into DEST (default: ./data):
#   DEST/furniture/Scopia/...   the Scopia furniture catalogue, ~400 OBJ models
#                               (package sweethome3d-furniture, CC-BY 3.0)
#   DEST/cgal/meshes/...        classic test meshes: pig, hand, dino, eight, armadillo...
#                               (package libcgal-demo, CGAL's sample data)
# Only downloads the .deb files (apt-get download) and unpacks them; installs nothing.
# Idempotent: what is already unpacked is kept. Usage: scripts/fetch-data.sh [DEST]
set -euo pipefail
DEST="${1:-$(cd "$(dirname "$0")/.." && pwd)/data}"
mkdir -p "$DEST"

fetch_deb() {  # fetch_deb PACKAGE TMPDIR -> unpacks PACKAGE's files into TMPDIR/x
  local pkg="$1" tmp="$2"
  if ! (cd "$tmp" && apt-get download "$pkg" >/dev/null 2>&1); then
    # A fresh machine may have no package lists yet.
    if [ "$(id -u)" -eq 0 ]; then apt-get update -qq >/dev/null 2>&1 || true; else sudo apt-get update -qq >/dev/null 2>&1 || true; fi
    (cd "$tmp" && apt-get download "$pkg" >/dev/null 2>&1) ||
      { echo "fetch-data: apt-get download $pkg failed" >&2; return 1; }
  fi
  dpkg -x "$tmp"/"$pkg"_*.deb "$tmp/x"
}

if [ ! -f "$DEST/furniture/Scopia/PluginFurnitureCatalog.properties" ]; then
  tmp="$(mktemp -d)"; chmod 755 "$tmp"
  fetch_deb sweethome3d-furniture "$tmp"
  mkdir -p "$DEST/furniture/Scopia"
  unzip -q -o "$tmp/x/usr/share/sweethome3d/furniture/Scopia.sh3f" -d "$DEST/furniture/Scopia"
  rm -rf "$tmp"
  echo "fetch-data: $(find "$DEST/furniture" -name '*.obj' | wc -l) furniture models in $DEST/furniture"
fi

if [ ! -d "$DEST/cgal/meshes" ]; then
  tmp="$(mktemp -d)"; chmod 755 "$tmp"
  fetch_deb libcgal-demo "$tmp"
  mkdir -p "$DEST/cgal"
  tar xzf "$tmp/x/usr/share/doc/libcgal-dev/data.tar.gz" -C "$tmp"
  cp -r "$tmp"/data/* "$DEST/cgal/"
  rm -rf "$tmp"
  echo "fetch-data: $(find "$DEST/cgal" -name '*.off' | wc -l) CGAL meshes in $DEST/cgal"
fi
