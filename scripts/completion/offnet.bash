# bash completion for the offnet tool. Installed to share/bash-completion/completions/offnet.
# It asks the tool itself (`offnet --help`, `offnet SUB --help`), so it never falls behind the
# flags. A flag whose placeholder lists its values (`--format orfd|kitti`) completes them; file and
# folder names are completed for the other flags that take a value.
_offnet() {
  local cur prev words cword
  _init_completion 2>/dev/null || {
    cur="${COMP_WORDS[COMP_CWORD]}"
    prev="${COMP_WORDS[COMP_CWORD - 1]}"
    cword=$COMP_CWORD
    words=("${COMP_WORDS[@]}")
  }
  local tool="${words[0]}"
  if [ "$cword" -eq 1 ]; then
    local subs
    subs=$("$tool" --help 2>/dev/null | sed -n 's/^  \([a-z][a-z-]*\) .*/\1/p')
    mapfile -t COMPREPLY < <(compgen -W "$subs --help --version" -- "$cur")
    return
  fi
  local sub="${words[1]}" help
  help=$("$tool" "$sub" --help 2>/dev/null) || return
  # A flag that takes a value: its help line has the placeholder one space after it (a switch's
  # help is padded with several). Complete paths for it.
  if [[ "$prev" == --* ]] && grep -Eq "^  ${prev} [^ ]" <<<"$help"; then
    local placeholder
    placeholder=$(sed -n "s/^  ${prev} \([^ ]*\).*/\1/p" <<<"$help" | head -n 1)
    # Lower-case words joined by '|', no dot (C.pcd|C.ply names files): the flag's values.
    if [[ "$placeholder" == *"|"* && "$placeholder" =~ ^[a-z0-9|-]+$ ]]; then
      mapfile -t COMPREPLY < <(compgen -W "${placeholder//|/ }" -- "$cur")
      return
    fi
    if grep -Eq "^  ${prev} (DIR|PATH|ROOT)" <<<"$help"; then
      mapfile -t COMPREPLY < <(compgen -d -- "$cur")
    else
      mapfile -t COMPREPLY < <(compgen -f -- "$cur")
    fi
    return
  fi
  local flags
  flags=$(sed -n 's/^  \(--[a-z0-9-]*\).*/\1/p' <<<"$help")
  mapfile -t COMPREPLY < <(compgen -W "$flags --help" -- "$cur")
  # merge, convert: positional files.
  if [ ${#COMPREPLY[@]} -eq 0 ] && [[ "$cur" != --* ]]; then
    mapfile -t COMPREPLY < <(compgen -f -- "$cur")
  fi
}
complete -F _offnet offnet
