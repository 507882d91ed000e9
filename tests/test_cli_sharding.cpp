// Sharded evaluation (issue 15): the shard split (balanced, disjoint, covering), --shard auto from
// a Slurm array or a Kubernetes indexed job, --frames lists, and that 3 shards merged -- from their
// reports or their per-frame records -- equal one run exactly, as does a run killed half way and
// resumed (also from a torn last line). merge and --resume refuse runs that differ, naming the
// field. The expected values are the unsharded run's own counts: integer confusion matrices whose
// sum must not change by splitting, so the comparisons are exact.
#include <gtest/gtest.h>
#include <unistd.h>

#include "support/golden_skip.hpp"

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "offnet/digest.hpp"
#include "offnet/error.hpp"
#include "offnet/orfd_dataset.hpp"
#include "support/cli_run.hpp"
#include "support/golden.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using offnet::test::run_command;

using offnet::test::read_file;
using offnet::test::cli;

namespace {

std::string dir() { return std::string(OFFNET_BINARY_DIR) + "/sharding"; }

json read_json(const std::string& p) { return json::parse(read_file(p)); }

// Synthetic ORFD split: 2 sequences x 10 frames (small images: the geometric baseline runs tens of
// frames a second, so a run lasts long enough to be killed half way).
const std::string& dataset() {
    static const std::string root = [] {
        const std::string r = dir() + "/synthetic";
        EXPECT_TRUE(offnet::test::make_folder_once(
            r, std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR + "/scripts/golden/make_synthetic_orfd.py --out " +
                   r +
                   " --width 320 --height 180 --splits testing --sequences 2 --frames 10 --seed 11"
                   " > /dev/null"))
            << "scripts/golden/make_synthetic_orfd.py failed for " << r;
        return r;
    }();
    return root;
}

const std::string kRun = " --model geometric --size 320x160 ";

// The unsharded run's report (made once).
const json& single_run() {
    static const json j = [] {
        // Per process: two tests that both want it must not write its log at once.
        const std::string one = dir() + "/single-" + std::to_string(::getpid());
        fs::create_directories(one);
        const std::string out = one + "/single.json";
        EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--json " + out, one + "/single.log"), 0)
            << read_file(one + "/single.log");
        return read_json(out);
    }();
    return j;
}

// The fields that must be equal between a merged or resumed run and the single run.
void expect_same_result(const json& got, const json& want) {
    EXPECT_EQ(got.at("confusion"), want.at("confusion"));
    EXPECT_EQ(got.at("sequences"), want.at("sequences"));
    EXPECT_EQ(got.at("frames"), want.at("frames"));
    EXPECT_EQ(got.at("skipped"), want.at("skipped"));
    for (const char* k : {"accuracy", "precision", "recall", "f_score", "iou"}) EXPECT_EQ(got.at(k), want.at(k)) << k;
    EXPECT_EQ(got.at("identity"), want.at("identity"));
}

std::vector<json> lines_of(const std::string& path) {
    std::vector<json> out;
    std::istringstream in(read_file(path));
    for (std::string line; std::getline(in, line);)
        if (!line.empty()) out.push_back(json::parse(line));
    return out;
}

}  // namespace

TEST(Sharding, ShardRangesAreBalancedDisjointAndCovering) {
    for (size_t total : {0u, 1u, 5u, 6u, 7u, 2555u})
        for (int count : {1, 2, 3, 7, 16}) {
            size_t next = 0, smallest = total, largest = 0;
            for (int i = 0; i < count; ++i) {
                const auto [b, e] = offnet::shard_range(total, {i, count});
                EXPECT_EQ(b, next) << "shard " << i << "/" << count << " of " << total
                                   << " starts where the last ended";
                next = e;
                smallest = std::min(smallest, e - b);
                largest = std::max(largest, e - b);
            }
            EXPECT_EQ(next, total) << "the shards of " << total << " cover every frame";
            EXPECT_LE(largest - std::min(smallest, largest), 1u) << total << " frames in " << count << " shards";
        }
    EXPECT_EQ(offnet::parse_frame_shard("2/3").index, 2);
    for (const char* bad : {"3/3", "-1/3", "1/0", "1", "a/b", "1/3x", "/3", "1/"})
        EXPECT_THROW(offnet::parse_frame_shard(bad), offnet::InvalidArgument) << bad;
    EXPECT_THROW(offnet::shard_range(5, {3, 3}), offnet::InvalidArgument);
}

TEST(Sharding, Sha256MatchesTheStandardAndHashlib) {
    // FIPS 180-4 examples (one and two blocks), the empty message, and a file through Python.
    EXPECT_EQ(offnet::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    EXPECT_EQ(offnet::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    EXPECT_EQ(offnet::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    fs::create_directories(dir());
    const std::string file = dir() + "/digest_input.bin", want = dir() + "/digest_hashlib.txt";
    std::string bytes;
    for (int i = 0; i < 3'000'017; ++i) bytes.push_back(static_cast<char>((i * 131) ^ (i >> 7)));
    std::ofstream(file, std::ios::binary) << bytes;
    ASSERT_EQ(run_command(std::string(OFFNET_PYTHON) + " -c \"import hashlib,sys; print(hashlib.sha256(open('" + file +
                          "','rb').read()).hexdigest())\" > " + want),
              0);
    EXPECT_EQ(offnet::sha256_file(file) + "\n", read_file(want));
    EXPECT_EQ(offnet::sha256_hex(bytes), offnet::sha256_file(file));
}

TEST(Sharding, ThreeShardsMergedEqualOneRun) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const json& single = single_run();
    ASSERT_EQ(single.at("frames"), 20);
    std::string reports, records;
    std::set<std::string> seen;
    for (int i = 0; i < 3; ++i) {
        const std::string base = dir() + "/shard" + std::to_string(i);
        fs::remove(base + ".jsonl");
        ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--shard " + std::to_string(i) + "/3 --json " + base +
                          ".json --records " + base + ".jsonl",
                      base + ".log"),
                  0)
            << read_file(base + ".log");
        reports += " " + base + ".json";
        records += " " + base + ".jsonl";
        size_t frames = 0;
        for (const json& l : lines_of(base + ".jsonl")) {
            if (l.at("record") != "frame") continue;
            ++frames;
            EXPECT_TRUE(
                seen.insert(l.at("sequence").get<std::string>() + "/" + l.at("frame").get<std::string>()).second)
                << "a frame in two shards";
        }
        EXPECT_TRUE(frames == 6 || frames == 7) << "20 frames in 3 shards: 6 or 7 each, got " << frames;
    }
    EXPECT_EQ(seen.size(), 20u) << "the shards cover the split";
    // Progress and notes go to stderr, and --quiet silences them; --verbose adds per-frame times.
    const std::string quiet = dir() + "/quiet", loud = dir() + "/verbose";
    ASSERT_EQ(run_command(std::string(OFFNET_CLI) + " eval --data " + dataset() + kRun + "--shard 0/3 --quiet > " +
                          quiet + ".out 2> " + quiet + ".err"),
              0);
    EXPECT_EQ(read_file(quiet + ".err"), "") << "--quiet: nothing on stderr";
    EXPECT_NE(read_file(quiet + ".out").find("this run"), std::string::npos) << "--quiet keeps the results";
    EXPECT_EQ(read_file(quiet + ".out").find("eval 1/"), std::string::npos) << "progress is not on stdout";
    ASSERT_EQ(run_command(std::string(OFFNET_CLI) + " eval --data " + dataset() + kRun + "--shard 0/3 --verbose > " +
                          loud + ".out 2> " + loud + ".err"),
              0);
    EXPECT_NE(read_file(loud + ".err").find("eval 1/"), std::string::npos) << read_file(loud + ".err");
    EXPECT_NE(read_file(loud + ".err").find(" ms;"), std::string::npos) << "per-frame stage times";
    EXPECT_NE(read_file(loud + ".err").find("subgroup"), std::string::npos) << "the device";
    const std::string log = dir() + "/merge.log";
    ASSERT_EQ(cli("merge" + reports + " --json " + dir() + "/merged_reports.json", log), 0) << read_file(log);
    expect_same_result(read_json(dir() + "/merged_reports.json"), single);
    EXPECT_NE(read_file(log).find("this run"), std::string::npos) << "merge prints eval's table";
    ASSERT_EQ(cli("merge" + records + " --json " + dir() + "/merged_records.json", log), 0) << read_file(log);
    expect_same_result(read_json(dir() + "/merged_records.json"), single);
    // Records carry no timing: merge says so rather than print a rate of 0.00.
    EXPECT_NE(read_file(log).find("(no timing in the inputs)"), std::string::npos) << read_file(log);
    EXPECT_EQ(read_file(log).find("0.00 frames/s"), std::string::npos) << read_file(log);

    // Refusals, each naming what is wrong.
    const std::string s0 = dir() + "/shard0.json", s1 = dir() + "/shard1.json";
    EXPECT_EQ(cli("merge " + s0 + " " + s1 + " " + s0, log), 1);
    EXPECT_NE(read_file(log).find("shard 0/3 is in both"), std::string::npos) << read_file(log);
    EXPECT_EQ(cli("merge " + s0 + " " + s1, log), 1);
    EXPECT_NE(read_file(log).find("missing"), std::string::npos) << read_file(log);
    ASSERT_EQ(cli("merge " + s0 + " " + s1 + " --partial --json " + dir() + "/partial.json", log), 0);
    EXPECT_EQ(read_json(dir() + "/partial.json").at("complete"), false);
    EXPECT_EQ(read_json(dir() + "/partial.json").at("missing_shards"), json::array({2}));
    EXPECT_EQ(cli("merge " + dir() + "/partial.json " + dir() + "/shard2.json", log), 1) << "an incomplete merge";
    // Shard 0's records with one frame of shard 1 added, merged with shard 1's report (which names
    // no frames): that frame would count twice. Each input holds at most its shard's block.
    {
        std::string extra;
        for (const json& l : lines_of(dir() + "/shard1.jsonl"))
            if (l.at("record") == "frame") {
                extra = l.dump() + "\n";
                break;
            }
        ASSERT_FALSE(extra.empty());
        const std::string forged = dir() + "/shard0_forged.jsonl";
        std::ofstream(forged) << read_file(dir() + "/shard0.jsonl") << extra;
        EXPECT_EQ(cli("merge " + forged + " " + s1 + " " + dir() + "/shard2.json", log), 1) << read_file(log);
        EXPECT_NE(read_file(log).find("but its shard 0/3 of the 20-frame split hold"), std::string::npos)
            << read_file(log);
    }
    // Another size, protocol or shard count: not the same run.
    const std::string other = dir() + "/other";
    ASSERT_EQ(cli("eval --data " + dataset() + " --model geometric --size 288x160 --shard 2/3 --json " + other +
                      "_size.json",
                  log),
              0);
    EXPECT_EQ(cli("merge " + s0 + " " + s1 + " " + other + "_size.json", log), 1);
    EXPECT_NE(read_file(log).find("differ in size"), std::string::npos) << read_file(log);
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--protocol full --shard 2/3 --json " + other + "_proto.json",
                  log),
              0);
    EXPECT_EQ(cli("merge " + s0 + " " + s1 + " " + other + "_proto.json", log), 1);
    EXPECT_NE(read_file(log).find("differ in protocol"), std::string::npos) << read_file(log);
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--max-angle 15 --shard 2/3 --json " + other + "_opt.json", log),
              0);
    EXPECT_EQ(cli("merge " + s0 + " " + s1 + " " + other + "_opt.json", log), 1);
    EXPECT_NE(read_file(log).find("differ in options"), std::string::npos) << read_file(log);
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--shard 1/4 --json " + other + "_count.json", log), 0);
    EXPECT_EQ(cli("merge " + s0 + " " + other + "_count.json", log), 1);
    EXPECT_NE(read_file(log).find("a shard of 4"), std::string::npos) << read_file(log);
    EXPECT_EQ(cli("merge " + dir() + "/nope.json", log), 1);
    EXPECT_EQ(cli("merge " + dir() + "/shard0.log", log), 2) << "neither a report nor records";
    EXPECT_EQ(cli("merge", log), 2);
}

TEST(Sharding, KilledRunResumedEqualsOneRun) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const json& single = single_run();
    const std::string rec = dir() + "/killed.jsonl", log = dir() + "/killed.log";
    fs::remove(rec);
    // Killed (SIGKILL: no handler runs) once a few frames are on disk; wherever the kill lands,
    // the resumed run must give the single run's numbers.
    ASSERT_EQ(run_command("(" + std::string(OFFNET_CLI) + " eval --data " + dataset() + kRun + "--records " + rec +
                          " > " + log +
                          " 2>&1 & pid=$!; for i in $(seq 3000); do"
                          " [ $(cat " +
                          rec +
                          " 2>/dev/null | wc -l) -ge 5 ] && break; sleep 0.01; done;"
                          " kill -9 $pid; wait $pid 2>/dev/null; true)"),
              0);
    const size_t recorded = lines_of(rec).size();
    EXPECT_GE(recorded, 5u) << read_file(log);
    EXPECT_LT(recorded, 21u) << "killed before the end (else this only tests a finished run)";
    // The run cannot be continued with --records (that would mix two runs' headers silently).
    EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--records " + rec, log), 2);
    EXPECT_NE(read_file(log).find("--resume"), std::string::npos) << read_file(log);
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--resume " + rec + " --json " + dir() + "/resumed.json", log), 0)
        << read_file(log);
    expect_same_result(read_json(dir() + "/resumed.json"), single);
    EXPECT_LT(read_json(dir() + "/resumed.json").at("frames_scored_now").get<int>(), 20) << "recorded frames reused";

    // A write cut short: the last line torn half way. It is ignored, cut off, and that frame redone.
    // The first run's header, 5 whole frame records, and the 6th cut short (the records file now
    // holds two headers, the killed run's and the resumed run's, wherever the kill landed).
    const std::vector<json> lines = lines_of(rec);
    std::vector<json> frames;
    for (const json& l : lines)
        if (l.at("record") == "frame") frames.push_back(l);
    ASSERT_EQ(frames.size(), 20u);
    std::string text = lines[0].dump() + "\n";
    for (size_t i = 0; i < 5; ++i) text += frames[i].dump() + "\n";
    text += frames[5].dump().substr(0, 40);
    std::ofstream(rec, std::ios::binary | std::ios::trunc) << text;
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--resume " + rec + " --json " + dir() + "/torn.json", log), 0)
        << read_file(log);
    EXPECT_NE(read_file(log).find("torn last line"), std::string::npos) << read_file(log);
    expect_same_result(read_json(dir() + "/torn.json"), single);
    EXPECT_EQ(read_json(dir() + "/torn.json").at("frames_scored_now"), 15);
    for (const json& l : lines_of(rec)) EXPECT_TRUE(l.is_object()) << "every line whole after the resume";
    // Everything recorded: a resume scores nothing and still reports the whole split.
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--resume " + rec + " --json " + dir() + "/again.json", log), 0);
    expect_same_result(read_json(dir() + "/again.json"), single);
    EXPECT_EQ(read_json(dir() + "/again.json").at("frames_scored_now"), 0);
    EXPECT_NE(read_file(log).find("(20 from the records, 0 now), on "), std::string::npos) << read_file(log);
    EXPECT_EQ(read_file(log).find("0.00 frames/s"), std::string::npos) << "no frame ran: no rate" << read_file(log);
    // Another run's records: refused, naming the field.
    EXPECT_EQ(cli("eval --data " + dataset() + " --model geometric --size 288x160 --resume " + rec, log), 1);
    EXPECT_NE(read_file(log).find("differ in size"), std::string::npos) << read_file(log);
    EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--shard 0/2 --resume " + rec, log), 1);
    EXPECT_NE(read_file(log).find("shard"), std::string::npos) << read_file(log);
    // A damaged line in the middle is an error naming the line, not a silent skip.
    std::ofstream(rec, std::ios::binary | std::ios::trunc)
        << lines[0].dump() + "\n{not json\n" + frames[0].dump() + "\n";
    EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--resume " + rec, log), 1);
    EXPECT_NE(read_file(log).find("line 2"), std::string::npos) << read_file(log);
    // Integers are read exactly: a shard count past int (a double to JSON) or a negative frame
    // count is refused, not converted (libFuzzer's first records finding was such a count).
    const std::vector<std::tuple<std::string, std::string, json>> integers = {{"/shard/count", "count", 9.2e19},
                                                                              {"/shard/index", "index", 0.5},
                                                                              {"/identity/frames_total", "frames_total",
                                                                               -3}};
    for (const auto& [pointer, field, value] : integers) {
        json header = lines[0];
        header[json::json_pointer(pointer)] = value;
        std::ofstream(rec, std::ios::binary | std::ios::trunc) << header.dump() + "\n" + frames[0].dump() + "\n";
        EXPECT_EQ(cli("merge " + rec, log), 1) << field << value;
        EXPECT_NE(read_file(log).find("field \"" + field + "\" is " + value.dump() + ", expected an integer from"),
                  std::string::npos)
            << read_file(log);
    }
}

TEST(Sharding, ShardAutoReadsSlurmAndKubernetes) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const std::string log = dir() + "/auto.log";
    fs::create_directories(dir());
    // Slurm array --array=1-3: task 2 is shard 1 of 3, the same frames as --shard 1/3.
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--shard auto --json " + dir() + "/auto_slurm.json", log,
                  "SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_COUNT=3"),
              0)
        << read_file(log);
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--shard 1/3 --json " + dir() + "/auto_explicit.json", log), 0);
    const json a = read_json(dir() + "/auto_slurm.json"), b = read_json(dir() + "/auto_explicit.json");
    EXPECT_EQ(a.at("confusion"), b.at("confusion"));
    EXPECT_EQ(a.at("shards"), b.at("shards"));
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--shard auto --shard-count 3 --json " + dir() + "/auto_k8s.json",
                  log, "env -u SLURM_ARRAY_TASK_ID JOB_COMPLETION_INDEX=1"),
              0)
        << read_file(log);
    EXPECT_EQ(read_json(dir() + "/auto_k8s.json").at("confusion"), b.at("confusion"));
    // Outside both, or malformed: usage errors that say what is missing.
    EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--shard auto", log,
                  "env -u SLURM_ARRAY_TASK_ID -u JOB_COMPLETION_INDEX"),
              2);
    EXPECT_NE(read_file(log).find("SLURM_ARRAY_TASK_ID"), std::string::npos) << read_file(log);
    EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--shard auto", log,
                  "env -u SLURM_ARRAY_TASK_ID JOB_COMPLETION_INDEX=1"),
              2);
    EXPECT_NE(read_file(log).find("--shard-count"), std::string::npos) << read_file(log);
    EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--shard auto", log,
                  "SLURM_ARRAY_TASK_ID=4 SLURM_ARRAY_TASK_MIN=0 SLURM_ARRAY_TASK_COUNT=3 SLURM_ARRAY_TASK_STEP=2"),
              2);
    EXPECT_NE(read_file(log).find("step"), std::string::npos) << read_file(log);
    EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--shard auto", log, "SLURM_ARRAY_TASK_ID=x"), 2);
    for (const char* bad : {"3/3", "0/0", "1", "a/2"}) {
        EXPECT_EQ(cli("eval --data " + dataset() + kRun + "--shard " + bad, log), 2) << bad;
        EXPECT_NE(read_file(log).find(std::string("--shard '") + bad + "'"), std::string::npos) << read_file(log);
        EXPECT_EQ(read_file(log).find("shard shard"), std::string::npos) << read_file(log);
    }
    // More shards than frames: an empty shard is a valid, empty report (an array larger than the split).
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--shard 0/40 --json " + dir() + "/empty.json", log), 0)
        << read_file(log);
    EXPECT_EQ(read_json(dir() + "/empty.json").at("frames"), 0);
}

TEST(Sharding, FrameListsSelectFramesAndInferShards) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    fs::create_directories(dir());
    const std::string rec = dir() + "/list_all.jsonl", log = dir() + "/list.log";
    fs::remove(rec);
    ASSERT_EQ(cli("eval --data " + dataset() + kRun + "--records " + rec, log), 0) << read_file(log);
    // A list of three frames named by different files of theirs (image, label, depth).
    const std::string seq = dataset() + "/testing/synth_01";
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(seq + "/image_data")) names.push_back(e.path().stem().string());
    std::sort(names.begin(), names.end());
    const std::string list = dir() + "/frames.txt";
    std::ofstream(list) << "# three frames\n"
                        << seq << "/image_data/" << names[1] << ".png\n\n"
                        << seq << "/gt_image/" << names[4] << "_fillcolor.png\n"
                        << "  " << seq << "/dense_depth/" << names[7] << ".png  \n";
    ASSERT_EQ(cli("eval --frames " + list + kRun + "--json " + dir() + "/list.json", log), 0) << read_file(log);
    const json got = read_json(dir() + "/list.json");
    EXPECT_EQ(got.at("frames"), 3);
    // Its confusion is the sum of those frames' records in the whole split's run.
    uint64_t want[2][2] = {{0, 0}, {0, 0}};
    for (const json& l : lines_of(rec)) {
        if (l.at("record") != "frame" || l.at("sequence") != "synth_01") continue;
        const std::string f = l.at("frame");
        if (f != names[1] && f != names[4] && f != names[7]) continue;
        for (int r = 0; r < 2; ++r)
            for (int c = 0; c < 2; ++c) want[r][c] += l.at("official")[r][c].get<uint64_t>();
    }
    EXPECT_EQ(got.at("confusion"), json({{want[0][0], want[0][1]}, {want[1][0], want[1][1]}}));
    EXPECT_EQ(got.at("identity").at("split").get<std::string>().rfind("list ", 0), 0u);
    // One frame by its files (eval --image --gt): that frame's record in the split's run.
    const std::string ts = names[4];
    ASSERT_EQ(cli("eval" + kRun + "--image " + seq + "/image_data/" + ts + ".png --gt " + seq + "/gt_image/" + ts +
                      "_fillcolor.png --depth " + seq + "/dense_depth/" + ts + ".png --calib " + seq + "/calib/" + ts +
                      ".txt --json " + dir() + "/one.json",
                  log),
              0)
        << read_file(log);
    for (const json& l : lines_of(rec)) {
        if (l.at("record") == "frame" && l.at("sequence") == "synth_01" && l.at("frame") == ts) {
            EXPECT_EQ(read_json(dir() + "/one.json").at("confusion"), l.at("official"));
        }
    }
    EXPECT_EQ(cli("eval" + kRun + "--image " + seq + "/image_data/" + ts + ".png --depth " + seq + "/dense_depth/" +
                      ts + ".png --calib " + seq + "/calib/" + ts + ".txt",
                  log),
              1)
        << "no --gt: the frame cannot be scored";
    EXPECT_NE(read_file(log).find("--gt"), std::string::npos) << read_file(log);
    // Bad lists: a file outside a sequence's folders, a frame twice, an empty list.
    std::ofstream(dir() + "/bad1.txt") << seq << "/image_data/" << names[1] << ".png\n" << list << "\n";
    EXPECT_EQ(cli("eval --frames " + dir() + "/bad1.txt" + kRun, log), 2);
    EXPECT_NE(read_file(log).find("line 2"), std::string::npos) << read_file(log);
    std::ofstream(dir() + "/bad2.txt") << seq << "/image_data/" << names[1] << ".png\n"
                                       << seq << "/calib/" << names[1] << ".txt\n";
    EXPECT_EQ(cli("eval --frames " + dir() + "/bad2.txt" + kRun, log), 2);
    EXPECT_NE(read_file(log).find("twice"), std::string::npos) << read_file(log);
    // The same file twice, once through "..": one frame, listed twice.
    std::ofstream(dir() + "/bad2b.txt") << seq << "/image_data/" << names[1] << ".png\n"
                                        << seq << "/image_data/../image_data/" << names[1] << ".png\n";
    EXPECT_EQ(cli("eval --frames " + dir() + "/bad2b.txt" + kRun, log), 2);
    EXPECT_NE(read_file(log).find("line 2: frame synth_01/" + names[1] + " is listed twice"), std::string::npos)
        << read_file(log);
    std::ofstream(dir() + "/bad3.txt") << "# nothing\n";
    EXPECT_EQ(cli("eval --frames " + dir() + "/bad3.txt" + kRun, log), 2);
    EXPECT_EQ(cli("eval --frames " + list + " --data " + dataset() + kRun, log), 2);

    // infer --shard writes exactly its shard's frames.
    const std::string out = dir() + "/infer_shard";
    fs::remove_all(out);
    ASSERT_EQ(cli("infer --data " + dataset() + kRun + "--shard 2/3 --out " + out, log), 0) << read_file(log);
    size_t masks = 0;
    for (const auto& e : fs::recursive_directory_iterator(out))
        if (e.path().string().find("_mask.png") != std::string::npos) ++masks;
    EXPECT_EQ(masks, 7u) << "frames 13..19 of 20";
}

TEST(Sharding, ReportsAreValidJsonWhateverTheFolderNames) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    // A sequence folder named with a quote, a backslash and non-ASCII letters.
    const std::string root = dir() + "/odd_names";
    fs::remove_all(root);
    fs::create_directories(root + "/testing");
    fs::create_directory_symlink(dataset() + "/testing/synth_00", root + "/testing/seq \"a\"\\b é");
    const std::string json_out = dir() + "/odd.json", rec = dir() + "/odd.jsonl", log = dir() + "/odd.log";
    fs::remove(rec);
    ASSERT_EQ(cli("eval --data " + root + kRun + "--json " + json_out + " --records " + rec, log), 0) << read_file(log);
    // The other reports, with the odd folder in them where they name one.
    const std::string odd_seq = root + "/testing/seq \"a\"\\b é";
    ASSERT_EQ(cli("merge " + json_out + " --json " + dir() + "/odd_merge.json", log), 0) << read_file(log);
    ASSERT_EQ(cli("devices --json > " + dir() + "/odd_devices.json; true", log), 0);
    ASSERT_EQ(cli("bench --ops --op layernorm --rounds 1 --json " + dir() + "/odd_ops.json", log), 0) << read_file(log);
    ASSERT_EQ(cli("bench --variant b1 --size 64x64 --rounds 1 --no-sensor --json " + dir() + "/odd_bench.json", log), 0)
        << read_file(log);
    ASSERT_EQ(cli("bench --sensor-only --size 64x64 --rounds 1 --json " + dir() + "/odd_sensor.json", log), 0)
        << read_file(log);
    ASSERT_EQ(cli("validate --variant b1 --size 64x64 --data '" + odd_seq + "' --json " + dir() + "/odd_validate.json",
                  log),
              0)
        << read_file(log);
    // Python's json module is the independent parser here.
    const std::string check = dir() + "/odd_check.py";
    std::ofstream(check) << "import json, sys\n"
                            "r = json.load(open(sys.argv[1], encoding='utf-8'))\n"
                            "assert list(r['sequences']) == ['seq \"a\"\\\\b \\u00e9'], list(r['sequences'])\n"
                            "for line in open(sys.argv[2], encoding='utf-8'):\n"
                            "    json.loads(line)\n"
                            "for p in sys.argv[3:]:\n"
                            "    r = json.load(open(p, encoding='utf-8'))\n"
                            "    assert r['schema'].startswith('offnet-'), (p, r['schema'])\n"
                            "    assert r['tool']['version'], p\n"
                            "v = json.load(open(sys.argv[6], encoding='utf-8'))\n"
                            "assert v['frame'].endswith('.png') and '\"a\"' in v['frame'], v['frame']\n"
                            "assert v['passed'] is True and len(v['configurations'][0]['cells']) > 10, v['passed']\n"
                            "b = json.load(open(sys.argv[7], encoding='utf-8'))\n"
                            "assert b['schema'] == 'offnet-bench/1' and b['sensor_dense_ms'] is None, b\n"
                            "assert b['median_ms'] > 0 and b['weights_sha256'] is None and b['seed'] == 0, b\n"
                            "t = json.load(open(sys.argv[8], encoding='utf-8'))\n"
                            "assert t['schema'] == 'offnet-bench-sensor/1' and t['sensor_lidar_ms'] > 0, t\n";
    ASSERT_EQ(run_command(std::string(OFFNET_PYTHON) + " " + check + " " + json_out + " " + rec + " " + dir() +
                          "/odd_merge.json " + dir() + "/odd_devices.json " + dir() + "/odd_ops.json " + dir() +
                          "/odd_validate.json " + dir() + "/odd_bench.json " + dir() + "/odd_sensor.json > " + log +
                          " 2>&1"),
              0)
        << read_file(log);
}

// A --frames list may hold the same sequence and timestamp in two splits: two frames. Records
// key frames by split too, so that such a run can be recorded, resumed and merged.
TEST(Sharding, SameFrameNameInTwoSplitsIsTwoFrames) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const std::string root = dir() + "/two_splits", seq = dataset() + "/testing/synth_01";
    fs::remove_all(root);
    fs::create_directories(root + "/testing");
    fs::create_directories(root + "/training");
    fs::copy(seq, root + "/testing/synth_01", fs::copy_options::recursive);
    fs::copy(seq, root + "/training/synth_01", fs::copy_options::recursive);
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(seq + "/image_data")) names.push_back(e.path().stem().string());
    std::sort(names.begin(), names.end());
    const std::string list = root + "/frames.txt", rec = root + "/run.jsonl", log = root + "/run.log";
    std::ofstream(list) << root << "/testing/synth_01/image_data/" << names[0] << ".png\n"
                        << root << "/training/synth_01/image_data/" << names[0] << ".png\n";
    ASSERT_EQ(cli("eval --frames " + list + kRun + "--records " + rec, log), 0) << read_file(log);
    ASSERT_EQ(cli("merge " + rec + " --json " + root + "/merged.json", log), 0) << read_file(log);
    EXPECT_EQ(read_json(root + "/merged.json").at("frames"), 2);
    // Resumed: both frames are recorded, so nothing runs again and the result is the same.
    ASSERT_EQ(cli("eval --frames " + list + kRun + "--resume " + rec + " --json " + root + "/resumed.json", log), 0)
        << read_file(log);
    EXPECT_EQ(read_json(root + "/resumed.json").at("frames"), 2);
    EXPECT_EQ(read_json(root + "/resumed.json").at("confusion"), read_json(root + "/merged.json").at("confusion"));
    // Records go to a regular file: a device is refused by name, not taken for an existing run.
    EXPECT_EQ(cli("eval --frames " + list + kRun + "--records /dev/full", log), 2);
    EXPECT_NE(read_file(log).find("--records /dev/full: not a regular file"), std::string::npos) << read_file(log);
}
