// Feeds a zip torch.save checkpoint to offnet::load_torch_checkpoint (reference/io/checkpoint_torch.cpp
// and zip_archive.cpp over libzip). Byte flips nearly always break an entry's CRC, so half the
// mutations are zip-aware: unpack the archive, mutate one entry's contents (or, now and then, its
// name), and re-pack it with valid CRCs; the other half mutate the raw bytes, which keeps the
// container checks under test. Findings: crashes, sanitizer reports, allocations beyond
// -rss_limit_mb, any exception other than offnet::Error, and entries whose values do not match
// their shape.
#include <zip.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <utility>
#include <vector>

#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace {

using Entries = std::vector<std::pair<std::string, std::string>>;  // name, contents

// The archive's entries, or false if it is not a readable zip or does not fit in max_size.
bool unpack(const uint8_t* data, size_t size, size_t max_size, Entries& entries) {
    zip_error_t error;
    zip_error_init(&error);
    zip_source_t* source = zip_source_buffer_create(data, size, 0, &error);
    zip_t* archive = source ? zip_open_from_source(source, ZIP_RDONLY, &error) : nullptr;
    zip_error_fini(&error);
    if (!archive) {
        if (source) zip_source_free(source);
        return false;
    }
    bool ok = true;
    size_t total = 0;
    const zip_int64_t n = zip_get_num_entries(archive, 0);
    for (zip_int64_t i = 0; i < n && ok; ++i) {
        zip_stat_t st;
        const char* name = zip_get_name(archive, static_cast<zip_uint64_t>(i), ZIP_FL_ENC_RAW);
        ok = name && zip_stat_index(archive, static_cast<zip_uint64_t>(i), 0, &st) == 0 && (st.valid & ZIP_STAT_SIZE) &&
             (total += st.size) <= max_size;
        if (!ok) break;
        std::string contents(static_cast<size_t>(st.size), '\0');
        zip_file_t* f = zip_fopen_index(archive, static_cast<zip_uint64_t>(i), 0);
        ok = f && zip_fread(f, contents.data(), contents.size()) == static_cast<zip_int64_t>(contents.size());
        if (f) zip_fclose(f);
        entries.emplace_back(name, std::move(contents));
    }
    zip_discard(archive);  // frees the source too
    return ok && !entries.empty();
}

// The entries as a zip of stored (uncompressed) entries, as torch.save writes them; 0 if it does
// not fit in max_size.
size_t pack(const Entries& entries, uint8_t* out, size_t max_size) {
    zip_error_t error;
    zip_error_init(&error);
    zip_source_t* sink = zip_source_buffer_create(nullptr, 0, 0, &error);
    zip_t* archive = sink ? zip_open_from_source(sink, ZIP_TRUNCATE, &error) : nullptr;
    zip_error_fini(&error);
    if (!archive) {
        if (sink) zip_source_free(sink);
        return 0;
    }
    zip_source_keep(sink);  // zip_close writes into it; we read it afterwards
    for (const auto& [name, contents] : entries) {
        zip_source_t* s = zip_source_buffer(archive, contents.data(), contents.size(), 0);
        const zip_int64_t index = s ? zip_file_add(archive, name.c_str(), s, ZIP_FL_OVERWRITE | ZIP_FL_ENC_RAW) : -1;
        if (index < 0) {
            if (s) zip_source_free(s);
            continue;  // e.g. an empty name after mutation: leave the entry out
        }
        zip_set_file_compression(archive, static_cast<zip_uint64_t>(index), ZIP_CM_STORE, 0);
    }
    size_t written = 0;
    if (zip_close(archive) == 0) {
        zip_stat_t st;
        if (zip_source_stat(sink, &st) == 0 && (st.valid & ZIP_STAT_SIZE) && st.size <= max_size &&
            zip_source_open(sink) == 0) {
            const zip_int64_t got = zip_source_read(sink, out, st.size);
            if (got == static_cast<zip_int64_t>(st.size)) written = static_cast<size_t>(got);
            zip_source_close(sink);
        }
    } else {
        zip_discard(archive);
    }
    zip_source_free(sink);
    return written;
}

// Mutates `s` in place with libFuzzer's own mutator, letting it grow by up to 64 bytes.
void mutate_string(std::string& s) {
    const size_t size = s.size();
    s.resize(size + 64);
    s.resize(LLVMFuzzerMutate(reinterpret_cast<uint8_t*>(s.data()), size, s.size()));
}

}  // namespace

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
    std::minstd_rand rng(seed);
    Entries entries;
    if (rng() % 2 == 0 && unpack(data, size, max_size, entries)) {
        // data.pkl holds the structure: give it half of the entry mutations.
        size_t pick = rng() % entries.size();
        if (rng() % 2 == 0) {
            for (size_t i = 0; i < entries.size(); ++i)
                if (entries[i].first.size() > 9 &&
                    entries[i].first.compare(entries[i].first.size() - 9, 9, "/data.pkl") == 0)
                    pick = i;
        }
        mutate_string(rng() % 8 == 0 ? entries[pick].first : entries[pick].second);
        if (const size_t packed = pack(entries, data, max_size)) return packed;
    }
    return LLVMFuzzerMutate(data, size, max_size);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return offnet_fuzz::fuzz_checkpoint_loader(data, size,
                                               [](const std::string& path, const offnet::EntryCheck& check) {
                                                   return offnet::load_torch_checkpoint(path, check);
                                               });
}
