#!/bin/sh
# layers.sh BUILD [--report] — the dependency graph of the compiled objects.
#
# Reads every object under BUILD/obj/{engine,db,api,server,cli} with nm,
# resolves each undefined symbol to the object that defines it and checks:
#   - module rules: engine -> engine; db -> db; api -> api, engine, db;
#     server -> server, api; cli -> cli, api and the compute pool (server/pool)
#     (the layering of README.md);
#   - no cycles between source files (a file that needs, through others,
#     a file that needs it).
# With --report it prints the module-to-module and file-to-file reference
# counts as well. Exit status 1 on any violation.
set -eu
BUILD=${1:-build}
REPORT=${2:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
objs=$(find "$BUILD/obj/engine" "$BUILD/obj/db" "$BUILD/obj/api" "$BUILD/obj/server" "$BUILD/obj/cli" \
  -name '*.o' 2>/dev/null | sort)
[ -n "$objs" ] || { echo "layers: no objects under $BUILD/obj (build first)"; exit 1; }
for o in $objs; do
  f=${o#"$BUILD"/obj/}
  f=${f%.o}
  [ -f "$f.c" ] || continue # an object left behind by a source that moved or went
  nm -P --defined-only "$o" | awk -v f="$f" '$2 ~ /^[TDBRVWGS]$/ { print $1, f }' >>"$tmp/def"
  nm -P -u "$o" | awk -v f="$f" '{ print f, $1 }' >>"$tmp/use"
done
awk -v report="$REPORT" '
  function module(f) { split(f, p, "/"); return p[1] }
  FNR == NR { def[$1] = $2; next }
  {
    if (!($2 in def)) next;            # libc, libraries
    a = $1; b = def[$2];
    if (a == b) next;
    if (!((a, b) in edge)) { edge[a, b] = 0; files[a]; files[b] }
    edge[a, b]++;
    ma = module(a); mb = module(b);
    mod[ma " -> " mb]++;
    if (!(ma == mb || (ma == "api" && (mb == "engine" || mb == "db")) ||
          (ma == "server" && mb == "api") || (ma == "cli" && (mb == "api" || b == "server/pool")))) {
      bad++;
      printf "layers: %s uses %s of %s (%s may not depend on %s)\n", a, $2, b, ma, mb;
    }
  }
  END {
    n = 0;
    for (f in files) { id[f] = n; name[n] = f; n++ }
    for (k in edge) { split(k, q, SUBSEP); r[id[q[1]], id[q[2]]] = 1 }
    for (k = 0; k < n; k++) for (i = 0; i < n; i++) if ((i, k) in r) for (j = 0; j < n; j++)
      if ((k, j) in r) r[i, j] = 1;
    for (i = 0; i < n; i++) {
      if (i in seen || !((i, i) in r)) continue;
      line = name[i]; seen[i];
      for (j = i + 1; j < n; j++) if ((i, j) in r && (j, i) in r) { line = line " " name[j]; seen[j] }
      printf "layers: cycle among %s\n", line; cyc++;
    }
    if (report != "") {
      print "module references (symbols used across modules, counted per use site):";
      for (k in mod) printf "  %-22s %5d\n", k, mod[k] | "sort";
      close("sort");
      print "file edges:";
      for (k in edge) { split(k, q, SUBSEP); printf "  %s -> %s %d\n", q[1], q[2], edge[k] | "sort" }
      close("sort");
    }
    if (bad || cyc) { printf "layers: %d forbidden references, %d file cycles\n", bad, cyc; exit 1 }
    print "layers ok (objects: no forbidden references, no cycles)";
  }' "$tmp/def" "$tmp/use"
