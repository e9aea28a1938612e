#!/usr/bin/env bash
# Markdown tables from lightbone-bench-retrieval JSON objects (one file per catalogue size).
# Usage: tests/bench/retrieval/report.sh data/bench/results/retrieval-*.json
set -euo pipefail
[ $# -gt 0 ] || { echo "usage: $0 RESULT.json..." >&2; exit 2; }
r1() { jq -r "$1" "$2"; }

echo "### In-process, one shard's index (3D query by a stored model, k = 10)"
echo
echo "| models | index | 1 thread: CPU p50 (wall p50) ms | all threads: CPU p50 (wall p50) ms | sketch, 2 drawings, 1 thread: CPU p50 ms | index bytes/model | RSS bytes/model | recall@10 | recall@10, family excluded |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for f in "$@"; do
  jq -r '. as $r | (.in_process // {}) | to_entries[] | .value as $v |
    "| \($r.catalogue.models) | \(.key) | \($v.one_thread.cpu_ms.p50 | . * 10 | round / 10) (\($v.one_thread.wall_ms.p50 | round)) | \($v.all_threads.cpu_ms.p50 | . * 10 | round / 10) (\($v.all_threads.wall_ms.p50 | round)) | \($v.sketch_one_thread.cpu_ms.p50 | . * 100 | round / 100) | \($v.index_bytes_per_model | round) | \($v.rss_bytes_per_model | round) | \($v.recall_at_10_vs_flat // "(reference)") | \($v.recall_at_10_family_excluded // "(reference)") |"' "$f"
done
echo
echo "### Through lightbone-gateway and S lightbone-shard processes on loopback (query by model id)"
echo
echo "| models | shards | index | p50 / p99 wall ms (1 client) | shard CPU ms/query | queries/s, C clients (p50 / p99 ms) | recall@10 vs exhaustive | same top 10 as in-process flat | exhaustive flag: recall, shard CPU ms | start-up: spawn to SERVING ms (shard's own) | shard RSS bytes/model (index's count) | by mesh: describe + search p50 ms |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for f in "$@"; do
  jq -r '. as $r | (.stack // [])[] |
    "| \($r.catalogue.models) | \(.shards) | \(.index) | \(.by_id_sequential.wall_ms.p50 | round) / \(.by_id_sequential.wall_ms.p99 | round) | \(.by_id_sequential.shard_cpu_ms_per_query | round) | \(.by_id_concurrent.qps | . * 100 | round / 100), C=\(.by_id_concurrent.clients) (\(.by_id_concurrent.wall_ms.p50 | round) / \(.by_id_concurrent.wall_ms.p99 | round)) | \(.by_id_sequential.recall_at_10_vs_exhaustive // "-") | \(.by_id_sequential.identical_to_inprocess_exhaustive // "-")/\(.by_id_sequential.of // "-") | \(if .by_id_exhaustive_flag then "\(.by_id_exhaustive_flag.recall_at_10_vs_inprocess_exhaustive), \(.by_id_exhaustive_flag.shard_cpu_ms_per_query | round)" else "-" end) | \(.startup.spawn_to_serving_ms | map(round) | join(", ")) (\(.startup.shard_startup_ms | map(round) | join(", "))) | \(.memory.rss_bytes_per_model | round) (\(.memory.index_bytes_per_model | round)) | \(if .by_mesh then "\(.by_mesh.describe_ms.p50 | round) + \(.by_mesh.search_ms.p50 | round)" else "-" end) |"' "$f"
done
echo
echo "### Catalogue: distance distributions, real set vs synthetic set of the same size (p10 / p50 / p90)"
echo
f="$1"
jq -r '.distance_distribution as $d | .catalogue as $c |
  "Real set: \($c.real_meshes) meshes (\($c.furniture_meshes) furniture, \($c.cgal_meshes) CGAL) x \($c.variants_per_mesh + 1) = \($d.set_size) descriptors; \($d.queries) queries (real originals).\n",
  "| distance | real | synthetic (noise \($c.noise)) |", "| --- | --- | --- |",
  "| copy to its original / parent | \($d.real_variant_to_original | "\(.p10) / \(.p50) / \(.p90)") | \($d.synthetic_to_parent | "\(.p10) / \(.p50) / \(.p90)") |",
  "| query to nearest | \($d.real.nearest | "\(.p10) / \(.p50) / \(.p90)") | \($d.synthetic.nearest | "\(.p10) / \(.p50) / \(.p90)") |",
  "| query to 10th nearest | \($d.real.tenth | "\(.p10) / \(.p50) / \(.p90)") | \($d.synthetic.tenth | "\(.p10) / \(.p50) / \(.p90)") |",
  "| query to median model | \($d.real.median | "\(.p10) / \(.p50) / \(.p90)") | \($d.synthetic.median | "\(.p10) / \(.p50) / \(.p90)") |"' "$f"
