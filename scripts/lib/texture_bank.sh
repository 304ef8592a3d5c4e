# shellcheck shell=bash
# Sourced by the training scripts: make_texture_bank DIR links the photographs of the Debian packages
# scripts/install_deps.sh installs (licences in data/README.md) into DIR, once (skipped when DIR
# exists; built under DIR.tmp and renamed, so an interrupted run leaves no half bank). Never ../shared/data.
make_texture_bank() {
  local tex=$1 n=0 dir f
  [ -d "$tex" ] && return 0
  rm -rf "$tex.tmp"
  mkdir -p "$tex.tmp"
  for dir in /usr/share/mypaint/backgrounds /usr/share/backgrounds/mate/nature /usr/share/games/colobot/textures; do
    [ -d "$dir" ] || { echo "texture bank: missing $dir (run scripts/install_deps.sh)" >&2; return 1; }
    while IFS= read -r -d '' f; do
      case "$f" in */interface/*) continue ;; esac
      n=$((n + 1))
      ln -s "$f" "$tex.tmp/$(printf %04d $n)_$(basename "$f")"
    done < <(find "$dir" -type f \( -iname '*.png' -o -iname '*.jpg' -o -iname '*.jpeg' \) -print0 | sort -z)
  done
  mv "$tex.tmp" "$tex"
}
