// Read-only access to a zip file through libzip (private to reference/io). Errors name the file and
// the entry.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

struct zip;

namespace offnet {

class ZipArchive {
public:
    explicit ZipArchive(const std::string& path);
    ~ZipArchive();
    ZipArchive(const ZipArchive&) = delete;
    ZipArchive& operator=(const ZipArchive&) = delete;

    const std::vector<std::string>& names() const { return names_; }
    bool contains(const std::string& name) const;
    // Uncompressed size of an entry (throws if absent).
    uint64_t entry_size(const std::string& name) const;
    // Whole entry; refuses entries larger than max_bytes (a guard against zip bombs).
    std::string read(const std::string& name, uint64_t max_bytes = uint64_t(1) << 34) const;
    const std::string& path() const { return path_; }

private:
    int64_t index_of(const std::string& name) const;

    std::string path_;
    struct zip* archive_ = nullptr;
    std::vector<std::string> names_;
};

}  // namespace offnet
