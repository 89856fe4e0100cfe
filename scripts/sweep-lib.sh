# Shared by the sweep scripts (sourced, not run): the l4kde binary, the
# output folder's runs.jsonl and a scratch folder, and how one plan result
# is recorded.

# sweep_init OUT: sets l4kde (building it unless $L4KDE names one), runs
# (OUT/runs.jsonl, emptied) and tmp (a scratch folder, removed at exit).
sweep_init() {
  l4kde=${L4KDE:-target/release/l4kde}
  if [[ -z ${L4KDE:-} ]]; then
    cargo build --release -p l4kde
  fi
  mkdir -p "$1"
  runs="$1/runs.jsonl"
  : >"$runs"
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
}

# sweep_record JSON NAME=VALUE...: appends the plan result in the file JSON
# to $runs, without its bulky fields, with the given fields set (a VALUE
# that parses as JSON is stored as that, any other as a string).
sweep_record() {
  python3 - "$@" >>"$runs" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
for pair in sys.argv[2:]:
    name, value = pair.split("=", 1)
    try:
        r[name] = json.loads(value)
    except ValueError:
        r[name] = value
for bulky in ("path", "progress", "improvements"):
    r.pop(bulky, None)
print(json.dumps(r))
PY
}
