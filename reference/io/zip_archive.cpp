#include "reference/io/zip_archive.hpp"

#include <zip.h>

#include <algorithm>

#include "offnet/error.hpp"

namespace offnet {

namespace {
std::string zip_code_message(int code) {
    zip_error_t err;
    zip_error_init_with_code(&err, code);
    std::string msg = zip_error_strerror(&err);
    zip_error_fini(&err);
    return msg;
}
}  // namespace

ZipArchive::ZipArchive(const std::string& path) : path_(path) {
    int code = 0;
    // ZIP_CHECKCONS makes libzip cross-check the central directory against the local headers, so a
    // truncated or spliced file is refused here rather than half-read later.
    archive_ = zip_open(path.c_str(), ZIP_RDONLY | ZIP_CHECKCONS, &code);
    if (!archive_)
        throw Error(path + ": cannot open as a zip archive (truncated or damaged?): " + zip_code_message(code));
    zip_int64_t n = zip_get_num_entries(archive_, 0);
    for (zip_int64_t i = 0; i < n; ++i) {
        const char* name = zip_get_name(archive_, static_cast<zip_uint64_t>(i), 0);
        names_.push_back(name ? name : "");
    }
}

ZipArchive::~ZipArchive() {
    if (archive_) zip_discard(archive_);  // read-only: nothing to write back
}

int64_t ZipArchive::index_of(const std::string& name) const {
    zip_int64_t i = zip_name_locate(archive_, name.c_str(), 0);
    return static_cast<int64_t>(i);
}

bool ZipArchive::contains(const std::string& name) const { return index_of(name) >= 0; }

uint64_t ZipArchive::entry_size(const std::string& name) const {
    int64_t i = index_of(name);
    require(i >= 0, path_ + ": zip has no entry '" + name + "'");
    zip_stat_t st;
    zip_stat_init(&st);
    require(zip_stat_index(archive_, static_cast<zip_uint64_t>(i), 0, &st) == 0 && (st.valid & ZIP_STAT_SIZE),
            path_ + ": cannot stat zip entry '" + name + "': " + zip_strerror(archive_));
    return st.size;
}

std::string ZipArchive::read(const std::string& name, uint64_t max_bytes) const {
    uint64_t size = entry_size(name);
    require(size <= max_bytes, path_ + ": zip entry '" + name + "' is " + std::to_string(size) +
                                   " bytes, more than the " + std::to_string(max_bytes) + " allowed");
    zip_file_t* f = zip_fopen_index(archive_, static_cast<zip_uint64_t>(index_of(name)), 0);
    require(f != nullptr, path_ + ": cannot open zip entry '" + name + "': " + zip_strerror(archive_));
    // The declared size is only a claim: grow the buffer as inflated bytes arrive (doubling, so
    // the copies stay linear), so a header that claims gigabytes costs nothing until the data
    // is really there.
    constexpr uint64_t kChunk = uint64_t(16) << 20;
    std::string data;
    uint64_t got = 0;
    while (got < size) {
        const uint64_t step = std::min(kChunk, size - got);
        if (got + step > data.capacity())
            data.reserve(static_cast<size_t>(std::min(size, std::max<uint64_t>(2 * data.capacity(), got + step))));
        data.resize(static_cast<size_t>(got + step));
        zip_int64_t r = zip_fread(f, &data[static_cast<size_t>(got)], step);
        if (r <= 0) {
            std::string why = r < 0 ? zip_file_strerror(f) : "unexpected end of data";
            zip_fclose(f);
            throw Error(path_ + ": cannot read zip entry '" + name + "' (" + std::to_string(got) + " of " +
                        std::to_string(size) + " bytes): " + why);
        }
        got += static_cast<uint64_t>(r);
        data.resize(static_cast<size_t>(got));
    }
    // One more read reaches end of stream, where libzip verifies the CRC.
    char extra;
    zip_int64_t tail = zip_fread(f, &extra, 1);
    std::string why = tail < 0 ? zip_file_strerror(f) : "";
    zip_fclose(f);
    require(tail == 0, path_ + ": zip entry '" + name + "' is damaged: " + (tail > 0 ? "longer than declared" : why));
    return data;
}

}  // namespace offnet
