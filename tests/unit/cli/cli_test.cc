// The CLI's gRPC-free parts: TSV and label parsing (hand-written and the real furniture
// catalogue), eval scoring against hand-computed PSB measures, the exact JSON shape of
// `search --json`, the distance matrix, and the files an ingest walks.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "clients/cli/eval.h"
#include "clients/cli/output.h"
#include "clients/cli/tsv.h"
#include "gtest/gtest.h"
#include "tests/util/test_data.h"

namespace lightbone::cli {
namespace {

namespace fs = std::filesystem;

TEST(ParseTsvTest, HeaderRowsCrlfAndBlankLines) {
  const auto table = ParseTsv("a\tb\tc\r\n1\t2\t3\r\n\n4\t5\n");
  ASSERT_TRUE(table.ok()) << table.status();
  EXPECT_EQ(table->header, (std::vector<std::string>{"a", "b", "c"}));
  ASSERT_EQ(table->rows.size(), 2u);
  EXPECT_EQ(table->rows[0], (std::vector<std::string>{"1", "2", "3"}));
  EXPECT_EQ(table->rows[1], (std::vector<std::string>{"4", "5", ""}));  // short row padded
  EXPECT_EQ(table->lines, (std::vector<size_t>{2, 4}));
}

TEST(ParseTsvTest, Errors) {
  EXPECT_EQ(ParseTsv("").status().code(), absl::StatusCode::kInvalidArgument);
  const auto wide = ParseTsv("a\tb\n1\t2\t3\n");
  EXPECT_EQ(wide.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(wide.status().message()).find("line 2"), std::string::npos);
}

TEST(ParseLabelsTest, IdColumnOrRowNumber) {
  const auto with_id = ParseLabels("class\tid\tmodel\tname\nchair\tc1\tchairs/c1.obj\tChair\n"
                                   "bed\tb1\tbeds/b1.obj\t\n");
  ASSERT_TRUE(with_id.ok()) << with_id.status();
  ASSERT_EQ(with_id->size(), 2u);
  EXPECT_EQ((*with_id)[0].id, "c1");
  EXPECT_EQ((*with_id)[0].cls, "chair");
  EXPECT_EQ((*with_id)[0].model, "chairs/c1.obj");
  EXPECT_EQ((*with_id)[0].name, "Chair");
  EXPECT_EQ((*with_id)[1].name, "b1");  // empty name falls back to the id
  EXPECT_EQ((*with_id)[1].line, 3u);

  const auto numbered = ParseLabels("model\tclass\nx.off\ta\ny.off\ta\nz.off\tb\n");
  ASSERT_TRUE(numbered.ok()) << numbered.status();
  ASSERT_EQ(numbered->size(), 3u);
  EXPECT_EQ((*numbered)[0].id, "1");
  EXPECT_EQ((*numbered)[2].id, "3");
  EXPECT_EQ((*numbered)[2].cls, "b");
}

TEST(ParseLabelsTest, Errors) {
  const auto no_class = ParseLabels("id\tmodel\na\tb.obj\n");
  EXPECT_EQ(no_class.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(no_class.status().message()).find("class"), std::string::npos);
  const auto dup = ParseLabels("id\tclass\tmodel\na\tx\t1.obj\na\ty\t2.obj\n");
  EXPECT_EQ(dup.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(dup.status().message()).find("line 3"), std::string::npos);
  const auto empty_model = ParseLabels("class\tmodel\nchair\t\n");
  EXPECT_EQ(empty_model.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ParseLabelsTest, RealFurnitureCatalogue) {
  if (!testing::HaveSharedDir()) GTEST_SKIP() << "no shared folder at " << testing::SharedDir();
  const std::string path = testing::FurnitureLabels();
  ASSERT_TRUE(testing::Exists(path)) << testing::MissingDataHint(path);
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const auto rows = ParseLabels(text.str());
  ASSERT_TRUE(rows.ok()) << rows.status();
  // One row per non-empty line after the header.
  std::istringstream lines(text.str());
  std::string line;
  size_t count = 0;
  std::getline(lines, line);
  while (std::getline(lines, line)) count += line.empty() ? 0 : 1;
  EXPECT_EQ(rows->size(), count);
  for (const LabelRow& row : *rows) {
    EXPECT_FALSE(row.cls.empty());
    EXPECT_TRUE(testing::Exists(testing::FurnitureRoot() + "/" + row.model)) << row.model;
  }
}

std::vector<LabelRow> Rows(const std::vector<std::pair<std::string, std::string>>& id_class) {
  std::vector<LabelRow> rows;
  for (const auto& [id, cls] : id_class) {
    LabelRow row;
    row.id = id;
    row.cls = cls;
    row.model = id + ".off";
    rows.push_back(row);
  }
  return rows;
}

TEST(QueryRowsTest, MiscSingletonsAndFailedRowsAreNotQueries) {
  const auto rows = Rows({{"a1", "a"}, {"a2", "a"}, {"b1", "b"}, {"b2", "b"}, {"m1", "misc"},
                          {"m2", "misc"}, {"c1", "c"}});
  const std::vector<bool> ingested = {true, true, true, false, true, true, true};
  // b has one ingested member left, misc never queries, c is a singleton.
  EXPECT_EQ(QueryRows(rows, ingested),
            (std::vector<bool>{true, true, false, false, false, false, false}));
}

TEST(ScoreEvalTest, HandComputedMeasures) {
  // Classes: a = {a1, a2}, b = {b1, b2}, plus a misc model and one id not in the TSV.
  const auto rows = Rows({{"a1", "a"}, {"a2", "a"}, {"b1", "b"}, {"b2", "b"}, {"m", "misc"}});
  const std::vector<bool> ingested(5, true);
  std::vector<Ranking> rankings(5);
  rankings[0] = {{"a2", 1}, {"b1", 2}, {"b2", 3}, {"m", 4}};              // a1: NN hit
  rankings[1] = {{"other", 0}, {"b1", 1}, {"a1", 2}, {"m", 3}, {"b2", 4}};  // a2: 2nd (after
                                                                            // filtering)
  rankings[2] = {{"b2", 5}, {"a1", 6}};                                     // b1: NN hit
  rankings[3] = {{"m", 1}, {"a1", 2}, {"a2", 3}};                           // b2: never
  rankings[4] = {{"a1", 1}};                                                // misc: ignored
  const std::vector<double> ms = {10, 20, 30, 40, 1000};
  const EvalReport report = ScoreEval(rows, ingested, rankings, ms);
  EXPECT_EQ(report.queries, 4u);
  EXPECT_EQ(report.models, 5u);
  EXPECT_DOUBLE_EQ(report.mean_query_ms, 25.0);  // misc's time is not a query's
  // C-1 = 1 for every query: NN = FT = "first hit relevant"; ST = relevant within 2 hits.
  EXPECT_DOUBLE_EQ(report.overall.nn, 0.5);  // a1, b1
  EXPECT_DOUBLE_EQ(report.overall.ft, 0.5);
  EXPECT_DOUBLE_EQ(report.overall.st, 0.75);  // a1, a2 (rank 2), b1
  // Per query, ScoreRanking of exactly the filtered relevance lists.
  const eval::Measures a1 = eval::ScoreRanking({true, false, false, false}, 1);
  const eval::Measures a2 = eval::ScoreRanking({false, true, false, false}, 1);
  const eval::Measures b1 = eval::ScoreRanking({true, false}, 1);
  const eval::Measures b2 = eval::ScoreRanking({false, false, false}, 1);
  EXPECT_DOUBLE_EQ(report.overall.dcg, (a1.dcg + a2.dcg + b1.dcg + b2.dcg) / 4);
  EXPECT_DOUBLE_EQ(report.overall.e, (a1.e + a2.e + b1.e + b2.e) / 4);
  ASSERT_EQ(report.per_class.size(), 2u);
  EXPECT_EQ(report.per_class[0].cls, "a");
  EXPECT_EQ(report.per_class[0].size, 2u);
  EXPECT_DOUBLE_EQ(report.per_class[0].mean.nn, 0.5);
  EXPECT_EQ(report.per_class[1].cls, "b");
  EXPECT_DOUBLE_EQ(report.per_class[1].mean.st, 0.5);

  const nlohmann::json json = EvalJson(report);
  for (const char* key : {"nn", "ft", "st", "e", "dcg", "queries", "models", "mean_query_ms"}) {
    EXPECT_TRUE(json.contains(key)) << key;
  }
  EXPECT_EQ(json["queries"], 4);
  EXPECT_EQ(json["models"], 5);
  EXPECT_DOUBLE_EQ(json["st"].get<double>(), 0.75);
  ASSERT_EQ(json["per_class"].size(), 2u);
  EXPECT_EQ(json["per_class"][0]["class"], "a");
  EXPECT_NE(EvalText(report).find("NN 0.500"), std::string::npos) << EvalText(report);
}

// eval --perturb: a mesh query's answer contains its own original. It is removed before
// scoring, so the measures equal those of the same ranking without it (what an id query,
// which the cluster answers without itself, would give); its rank is reported apart.
TEST(PerturbedEvalTest, OriginalRemovedBeforeScoringAndRankedApart) {
  const auto rows = Rows({{"a1", "a"}, {"a2", "a"}, {"a3", "a"}, {"b1", "b"}, {"b2", "b"},
                          {"m", "misc"}});
  const std::vector<bool> ingested(6, true);
  // Rankings as an id query returns them (self excluded).
  std::vector<Ranking> by_id(6);
  by_id[0] = {{"a2", 1}, {"b1", 2}, {"a3", 3}, {"b2", 4}, {"m", 5}};
  by_id[1] = {{"b1", 1}, {"a1", 2}, {"a3", 3}, {"m", 4}, {"b2", 5}};
  by_id[2] = {{"m", 1}, {"b1", 2}, {"b2", 3}, {"a1", 4}, {"a2", 5}};
  by_id[3] = {{"b2", 1}, {"a1", 2}, {"a2", 3}, {"a3", 4}, {"m", 5}};
  by_id[4] = {{"a1", 1}, {"a2", 2}, {"b1", 3}, {"a3", 4}, {"m", 5}};
  // The perturbed answers: the same order with the original inserted at rank 1, at rank 2
  // tied with hit 1 (same distance: still counts as first), at rank 3, last (rank 6), and
  // missing (b2's answer was cut before reaching it).
  std::vector<Ranking> perturbed = by_id;
  auto insert_at = [&](size_t row, size_t position, double distance) {
    perturbed[row].insert(perturbed[row].begin() + static_cast<long>(position - 1),
                          {rows[row].id, distance});
  };
  insert_at(0, 1, 0.5);
  insert_at(1, 2, 1.0);  // b1 is at 1.0 too
  insert_at(2, 3, 2.5);
  insert_at(3, 6, 5.5);
  const std::vector<double> ms(6, 1);
  const EvalReport plain = ScoreEval(rows, ingested, by_id, ms);
  const EvalReport robust = ScoreEval(rows, ingested, perturbed, ms);
  EXPECT_EQ(robust.queries, 5u);
  EXPECT_DOUBLE_EQ(robust.overall.nn, plain.overall.nn);
  EXPECT_DOUBLE_EQ(robust.overall.ft, plain.overall.ft);
  EXPECT_DOUBLE_EQ(robust.overall.st, plain.overall.st);
  EXPECT_DOUBLE_EQ(robust.overall.e, plain.overall.e);
  EXPECT_DOUBLE_EQ(robust.overall.dcg, plain.overall.dcg);
  // Hand check of NN: a1 (a2 first), b1 (b2 first) relevant; a2, a3, b2 not.
  EXPECT_DOUBLE_EQ(robust.overall.nn, 2.0 / 5);

  const SelfRankReport self = SelfRanks(rows, ingested, perturbed);
  EXPECT_EQ(self.queries, 5u);  // misc is not a query
  EXPECT_EQ(self.first, 2u);
  EXPECT_EQ(self.first_strict, 1u);
  EXPECT_EQ(self.missing, 1u);
  EXPECT_DOUBLE_EQ(self.rank1_strict, 1.0 / 5);
  EXPECT_DOUBLE_EQ(self.rank1, 2.0 / 5);
  // Ranks 1, 1 (tie), 3, 6 and, for b2, its 5 hits + 1.
  EXPECT_DOUBLE_EQ(self.mean_rank, (1 + 1 + 3 + 6 + 6) / 5.0);

  nlohmann::json json = EvalJson(robust);
  AddSelfRankJson(self, "noise", &json);
  EXPECT_EQ(json["perturb"], "noise");
  EXPECT_DOUBLE_EQ(json["self_rank1"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(json["self_rank1_strict"].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(json["self_mean_rank"].get<double>(), 17.0 / 5);
  EXPECT_EQ(json["self_missing"], 1);
  EXPECT_DOUBLE_EQ(json["nn"].get<double>(), 0.4);
  const std::string text = SelfRankText(self, "noise");
  EXPECT_NE(text.find("perturbation noise: original ranked first for 40.0% of queries (2/5; "
                      "returned as hit 1: 1), mean rank 3.40"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("1 original(s) were not among the hits"), std::string::npos) << text;
}

TEST(PerturbedEvalTest, NoQueriesGivesZeros) {
  const auto rows = Rows({{"a1", "a"}, {"m", "misc"}});
  const SelfRankReport self = SelfRanks(rows, {true, true}, std::vector<Ranking>(2));
  EXPECT_EQ(self.queries, 0u);
  EXPECT_DOUBLE_EQ(self.rank1, 0);
  EXPECT_DOUBLE_EQ(self.mean_rank, 0);
}

TEST(DistanceMatrixTest, RowOrderDiagonalAndUnknowns) {
  const auto rows = Rows({{"x", "a"}, {"y", "a"}, {"z", "b"}});
  const std::vector<bool> ingested = {true, true, false};
  std::vector<Ranking> rankings(3);
  rankings[0] = {{"y", 12}, {"elsewhere", 1}};
  rankings[1] = {{"x", 12}};
  EXPECT_EQ(DistanceMatrixTsv(rows, ingested, rankings),
            "0\t12\tnan\n12\t0\tnan\nnan\tnan\tnan\n");
}

TEST(SearchJsonTest, ExactShape) {
  SearchSummary summary;
  summary.results = {{"pig", "Pig", 0}, {"cow", "cow", 1234}};
  summary.partial = true;
  summary.shards_answered = 2;
  summary.shards_total = 3;
  summary.failures = {{1, "127.0.0.1:9", "UNAVAILABLE: down"}};
  const std::string dumped = SearchJson(summary).dump();
  const std::string prefix =
      R"({"results":[{"id":"pig","name":"Pig","distance":0.0},)"
      R"({"id":"cow","name":"cow","distance":1234.0}],"partial":true,"shards_answered":2,)"
      R"("shards_total":3,)";
  EXPECT_EQ(dumped.substr(0, prefix.size()), prefix) << dumped;
  const nlohmann::json parsed = nlohmann::json::parse(dumped);
  EXPECT_EQ(parsed["failures"][0]["shard"], 1);
  const std::string table = SearchTable(summary);
  EXPECT_NE(table.find("partial: answered 2/3 shards"), std::string::npos) << table;
  EXPECT_NE(table.find("   1           0  pig"), std::string::npos) << table;
  summary.partial = false;
  EXPECT_EQ(SearchTable(summary).find("partial"), std::string::npos);
  // Mesh queries say whether the rough-surface descriptor was added; others do not.
  EXPECT_FALSE(parsed.contains("query_eroded"));
  summary.mesh_query = true;
  summary.query_eroded = true;
  summary.query_fold_degrees = 41.5;
  const nlohmann::json mesh = nlohmann::json::parse(SearchJson(summary).dump());
  EXPECT_EQ(mesh["query_eroded"], true);
  EXPECT_NEAR(mesh["query_fold_degrees"].get<double>(), 41.5, 1e-9);
  EXPECT_NE(SearchTable(summary).find("rough query surface, folds 42 degrees"), std::string::npos);
}

TEST(SearchJsonTest, SkeletonReRankingAddsItsPartsOnlyWhenAskedFor) {
  SearchSummary summary;
  summary.results = {{"pig", "Pig", 0.31, 0, 1.0}, {"cow", "cow", 1.2, 1500, 0.55}};
  EXPECT_FALSE(nlohmann::json::parse(SearchJson(summary).dump()).contains("skeleton_reranked"));
  summary.skeleton_requested = true;
  summary.skeleton_reranked = true;
  summary.skeleton_note = "re-ranked the LightField top 2 (1 with a skeleton signature)";
  const nlohmann::json j = nlohmann::json::parse(SearchJson(summary).dump());
  EXPECT_EQ(j["skeleton_reranked"], true);
  EXPECT_EQ(j["skeleton_note"], summary.skeleton_note);
  EXPECT_NEAR(j["results"][1]["lightfield_distance"].get<double>(), 1500, 1e-9);
  EXPECT_NEAR(j["results"][1]["skeleton_distance"].get<double>(), 0.55, 1e-9);
  const std::string table = SearchTable(summary);
  EXPECT_NE(table.find("combined  lightfield  skeleton"), std::string::npos) << table;
  EXPECT_NE(table.find("   2      1.2000        1500     0.550  cow"), std::string::npos) << table;
  EXPECT_NE(table.find("(skeleton: re-ranked the LightField top 2"), std::string::npos) << table;
  // Asked for but not done (the query has no skeleton): the plain table and the reason.
  summary.skeleton_reranked = false;
  summary.skeleton_note = "not re-ranked: the query has no skeleton (no interior)";
  const std::string plain = SearchTable(summary);
  EXPECT_EQ(plain.find("combined"), std::string::npos) << plain;
  EXPECT_NE(plain.find("(skeleton: not re-ranked"), std::string::npos) << plain;
  EXPECT_FALSE(nlohmann::json::parse(SearchJson(summary).dump())["results"][0].contains("skeleton_distance"));
}

TEST(CollectMeshFilesTest, RecursiveIdsAndExtensions) {
  const fs::path root = fs::path(::testing::TempDir()) / "lightbone_cli_collect";
  fs::remove_all(root);
  fs::create_directories(root / "chairs" / "wood");
  for (const char* f : {"chairs/wood/c1.OBJ", "chairs/c2.off", "b.glb", "notes.txt", "x.mtl"}) {
    std::ofstream(root / f) << "x";
  }
  const auto files = CollectMeshFiles({root.string()});
  ASSERT_TRUE(files.ok()) << files.status();
  std::vector<std::string> ids;
  for (const auto& f : *files) ids.push_back(f.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"b", "chairs/c2", "chairs/wood/c1"}));
  const auto single = CollectMeshFiles({(root / "notes.txt").string()});
  ASSERT_TRUE(single.ok());
  ASSERT_EQ(single->size(), 1u);  // a file named explicitly is taken as is
  EXPECT_EQ((*single)[0].id, "");
  EXPECT_EQ(CollectMeshFiles({(root / "missing").string()}).status().code(),
            absl::StatusCode::kNotFound);
  fs::remove_all(root);
  EXPECT_TRUE(IsMeshExtension("3DS"));
  EXPECT_FALSE(IsMeshExtension("mtl"));
  EXPECT_EQ(FormatDuration(65), "1m05s");
  EXPECT_EQ(FormatDuration(3.25), "3.2s");
}

}  // namespace
}  // namespace lightbone::cli
