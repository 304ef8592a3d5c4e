# shellcheck shell=bash
# Sourced by the training scripts: make_texture_bank DIR links the photographs of the Debian packages
# scripts/install_deps.sh installs (licences in data/README.md) into DIR, once (skipped when DIR
# exists; built under DIR.tmp and renamed, so an interrupted run leaves no half bank). Never ../shared/data.
# make_wide_texture_bank DIR makes the same bank plus the desktop wallpapers (photographs of landscapes,
# plants, objects, and some abstract art) of plasma-workspace-wallpapers, ukui-wallpapers and
# lomiri-wallpapers, numbered after the first bank's files so that its draws keep their indices.
_bank_link() {  # DIR COUNTER_VAR FILE [LABEL]: links FILE as DIR/<next number>_<LABEL or its name>
  local -n counter=$2
  counter=$((counter + 1))
  ln -s "$3" "$1/$(printf %04d "$counter")_${4:-$(basename "$3")}"
}

_bank_link_folder() {  # DIR COUNTER_VAR FOLDER...: links every image under the folders, sorted
  local out=$1 count_var=$2 dir f
  shift 2
  for dir in "$@"; do
    [ -d "$dir" ] || { echo "texture bank: missing $dir (run scripts/install_deps.sh)" >&2; return 1; }
    while IFS= read -r -d '' f; do
      case "$f" in */interface/*) continue ;; esac
      _bank_link "$out" "$count_var" "$f"
    done < <(find "$dir" -type f \( -iname '*.png' -o -iname '*.jpg' -o -iname '*.jpeg' \) -print0 | sort -z)
  done
}

_bank_base() {  # DIR COUNTER_VAR
  _bank_link_folder "$1" "$2" /usr/share/mypaint/backgrounds /usr/share/backgrounds/mate/nature \
    /usr/share/games/colobot/textures
}

_bank_wallpapers() {  # DIR COUNTER_VAR
  local out=$1 count_var=$2 wall best f pkg
  # KDE ships each wallpaper at up to 12 sizes: take one, the widest that is at most 2560 px wide (else the
  # narrowest); the bank downscales every photograph to 1024 px on its shorter side anyway.
  [ -d /usr/share/wallpapers ] || { echo "texture bank: missing /usr/share/wallpapers (run scripts/install_deps.sh)" >&2; return 1; }
  for wall in /usr/share/wallpapers/*/; do
    best=$(find "$wall" -path '*/contents/images/*' -type f \( -iname '*.png' -o -iname '*.jpg' \) -printf '%f %p\n' |
           awk '{ split($1, wh, "x"); w = wh[1] + 0
                   if (w <= 2560 && w > bw) { bw = w; bp = $2 }
                   if (nw == 0 || w < nw) { nw = w; np = $2 } }
                 END { print (bp != "" ? bp : np) }')
    [ -n "$best" ] || continue
    _bank_link "$out" "$count_var" "$best" "$(basename "$wall")_$(basename "$best")"
  done
  for pkg in ukui-wallpapers lomiri-wallpapers; do
    dpkg -L "$pkg" > /dev/null 2>&1 || { echo "texture bank: package $pkg is not installed (run scripts/install_deps.sh)" >&2; return 1; }
    while IFS= read -r f; do
      _bank_link "$out" "$count_var" "$f"
    done < <(dpkg -L "$pkg" | grep -iE '\.(png|jpe?g)$' | sort)
  done
}

_bank_build() {  # DIR PART...: runs the parts into DIR.tmp with one counter, then renames; skipped when DIR exists
  local tex=$1 n=0 part
  shift
  [ -d "$tex" ] && return 0
  rm -rf "$tex.tmp"
  mkdir -p "$tex.tmp"
  for part in "$@"; do "$part" "$tex.tmp" n || return 1; done
  mv "$tex.tmp" "$tex"
}

make_texture_bank() { _bank_build "$1" _bank_base; }
make_wide_texture_bank() { _bank_build "$1" _bank_base _bank_wallpapers; }
