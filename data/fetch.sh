#!/usr/bin/env bash
# Extracts the sample data from Debian packages, without committing it:
#   data/hdri/*.exr    the 8 CC0 studio-light HDRIs of blender-data (1024x512 lat-long)
#   data/meshes/*.off  the sample meshes of libcgal-demo (bunny00.off, armadillo.off, ...)
#   data/meshes/bunny.ply  bunny00.off converted by Assimp (Mitsuba reads PLY, not OFF)
#   data/meshes/plant.ply  a seeded plant of thin leaves on stems, made by data/make_plant.py
#                          (Debian's python3, no packages) for data/scenes/plant.xml
# Uses apt-get download and dpkg -x into data/.cache; does nothing when the files are there.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
cache=$here/.cache
mkdir -p "$cache"

fetch_deb() { # package -> extracted tree under $cache/<package>
  local pkg=$1
  if [ ! -d "$cache/$pkg" ]; then
    (cd "$cache" && rm -f "${pkg}"_*.deb && apt-get download "$pkg" >/dev/null 2>&1 ||
       { apt-get update -qq && apt-get download "$pkg"; })
    rm -rf "$cache/$pkg.tmp"
    dpkg -x "$cache/${pkg}"_*.deb "$cache/$pkg.tmp"
    mv "$cache/$pkg.tmp" "$cache/$pkg"
    rm -f "$cache/${pkg}"_*.deb
  fi
}

if [ "$(ls "$here"/hdri/*.exr 2>/dev/null | wc -l)" -lt 8 ]; then
  fetch_deb blender-data
  src=$cache/blender-data/usr/share/blender/datafiles/studiolights/world
  mkdir -p "$here/hdri.tmp"
  cp "$src"/*.exr "$src"/license.txt "$here/hdri.tmp/"
  rm -rf "$here/hdri" && mv "$here/hdri.tmp" "$here/hdri"
  rm -rf "$cache/blender-data"
fi

if [ ! -f "$here/meshes/bunny00.off" ]; then
  fetch_deb libcgal-demo
  rm -rf "$here/meshes.tmp" && mkdir -p "$here/meshes.tmp"
  tar -xzf "$cache/libcgal-demo/usr/share/doc/libcgal-dev/data.tar.gz" -C "$here/meshes.tmp" \
      --wildcards 'data/meshes/*.off' --strip-components=2
  rm -rf "$here/meshes" && mv "$here/meshes.tmp" "$here/meshes"
  rm -rf "$cache/libcgal-demo"
fi

if [ ! -f "$here/meshes/bunny.ply" ]; then
  assimp export "$here/meshes/bunny00.off" "$here/meshes/bunny.ply.tmp" -fplyb >/dev/null
  mv "$here/meshes/bunny.ply.tmp" "$here/meshes/bunny.ply"
fi

if [ ! -f "$here/meshes/plant.ply" ]; then
  python3 "$here/make_plant.py" "$here/meshes/plant.ply" >/dev/null
fi

n_hdri=$(ls "$here"/hdri/*.exr | wc -l)
n_mesh=$(ls "$here"/meshes/*.off | wc -l)
echo "data: $n_hdri HDRIs in data/hdri, $n_mesh meshes in data/meshes"
