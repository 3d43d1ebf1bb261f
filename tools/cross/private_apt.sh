# Sourced (needs common.sh): apt for arm64 .debs with its own state in a folder, so the host's
# apt and dpkg are untouched (no `dpkg --add-architecture`); downloads are checked against
# Debian's archive keyring as a normal apt's are.
# private_apt DIR SUITES [SECURITY_SUITE]: makes DIR (lists, archives, debs/, sources) for
# deb.debian.org's SUITES (one string, space-separated) and, if given, debian-security's suite;
# sets APT_OPTS, the options every apt-get / apt-cache call then takes.
private_apt() {
  local dir="$1" suites="$2" security="${3:-}"
  mkdir -p "$dir/lists/partial" "$dir/archives/partial" "$dir/etc" "$dir/debs"
  {
    printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: %s\nComponents: main\n' "$suites"
    printf 'Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n'
    if [[ -n "$security" ]]; then
      printf '\nTypes: deb\nURIs: http://deb.debian.org/debian-security\nSuites: %s\nComponents: main\n' "$security"
      printf 'Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n'
    fi
  } >"$dir/etc/debian.sources"
  : >"$dir/status"
  APT_OPTS=(-o APT::Architecture=arm64 -o APT::Architectures::=arm64
    -o Dir::State::Lists="$dir/lists" -o Dir::State::status="$dir/status"
    -o Dir::Etc::SourceList=/dev/null -o Dir::Etc::SourceParts="$dir/etc"
    -o Dir::Etc::Preferences=/dev/null -o Dir::Etc::PreferencesParts=/dev/null
    -o Dir::Cache="$dir" -o Dir::Cache::Archives="$dir/archives")
}
