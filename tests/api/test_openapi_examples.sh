#!/bin/sh
# test_openapi_examples.sh — every request-body example of api/openapi.json
# (requestBody.content.*.example and .examples.*.value) is sent as it stands,
# with its content type, to a throwaway frame-server on a fresh demo store
# (tests/support/server.sh, as `make run` starts it), in the document's order
# of paths, and must answer the operation's documented success status (its
# lowest 2xx response). Before them one measured hemisphere is stored (id 1,
# an AAM netCDF sphere of the demo Bell 206B3 model, as the README makes
# one), which the /datasets "hemisphere" example refers to; the /identify
# example refers to the dataset the /datasets example stores (id 1).
# Needs curl and jq.
set -u
. "$(dirname "$0")/../support/server.sh"
fs_need curl jq
fs_start
trap fs_stop EXIT INT TERM
BASE=http://127.0.0.1:$PORT
fail=0
pass=0

# the measured hemisphere the examples refer to
curl -s -o "$W/sphere.nc" "$BASE/hemisphere" -d '{"model_id": 1, "format": "aam-netcdf",
  "condition": {"mu": 0.15, "mach_hover": 0.626, "ct": 0.0033, "lambda": 0.005}}'
st=$(curl -s -o /dev/null -w '%{http_code}' "$BASE/hemispheres?name=example" -H 'Content-Type: application/x-netcdf' \
  --data-binary @"$W/sphere.nc")
[ "$st" = 201 ] || { echo "FAIL: storing the hemisphere answered $st"; exit 1; }

DOC=$REPO/api/openapi.json
# one line per example: path <TAB> method <TAB> content type <TAB> name <TAB> status
jq -r '.paths | to_entries[] | .key as $p | .value | to_entries[]
  | select(.value | type == "object" and has("requestBody")) | .key as $m | .value as $op
  | ($op.responses | keys | map(select(test("^2"))) | min) as $st
  | $op.requestBody.content | to_entries[] | .key as $ct | .value
  | ((if has("example") then [{key: "example", value: .example}] else [] end)
     + ((.examples // {}) | to_entries | map({key: .key, value: .value.value})))[]
  | [$p, $m, $ct, .key, $st] | @tsv' "$DOC" >"$W/examples.tsv"
n=$(wc -l <"$W/examples.tsv")
[ "$n" -ge 8 ] || { echo "FAIL: only $n request examples found in $DOC"; exit 1; }

while IFS="$(printf '\t')" read -r path method ct name want; do
  jq -j --arg p "$path" --arg m "$method" --arg c "$ct" --arg n "$name" \
    '.paths[$p][$m].requestBody.content[$c] | (if $n == "example" and has("example") then .example
     else .examples[$n].value end) | if type == "string" then . else tojson end' "$DOC" >"$W/body"
  got=$(curl -s -o "$W/answer" -w '%{http_code}' -X "$(echo "$method" | tr a-z A-Z)" "$BASE$path" \
    -H "Content-Type: $ct" --data-binary @"$W/body")
  if [ "$got" = "$want" ]; then
    pass=$((pass + 1))
    echo "   ok   $method $path ($ct, $name): $got"
  else
    fail=$((fail + 1))
    echo "   FAIL $method $path ($ct, $name): $got, documented $want: $(head -c 300 "$W/answer")"
  fi
done <"$W/examples.tsv"
echo "   $pass of $n examples answered their documented status"
[ $fail = 0 ]
