// PLY reading and writing: ascii, binary_little_endian and binary_big_endian; any elements, any property
// order, scalar and list properties of every PLY type (char/int8 … double/float64). Values are held per
// property in their declared type, so a read–write round trip preserves every property, known or not, bit for
// bit.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace gh::io {

enum class PlyType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };
enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

int PlyTypeSize(PlyType type);
std::string PlyTypeName(PlyType type);  // the canonical header spelling: "float", "uchar", "int", …

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::kFloat32;  // scalar type, or the list's value type
    bool is_list = false;
    PlyType count_type = PlyType::kUInt8;  // list length type
    // Scalars: `count` values of `type`, native byte order. Lists: all values concatenated, with
    // `list_offsets` (count + 1 entries) marking each row's first value.
    std::vector<uint8_t> data;
    std::vector<int64_t> list_offsets;
};

class PlyElement {
  public:
    PlyElement() = default;
    PlyElement(std::string name, int64_t count) : name_(std::move(name)), count_(count) {}

    const std::string& name() const { return name_; }
    int64_t count() const { return count_; }
    const std::vector<PlyProperty>& properties() const { return properties_; }

    bool Has(const std::string& property) const;
    // Throws InputError(source, "element 'vertex' property 'x'", "missing") when absent.
    const PlyProperty& Property(const std::string& property, const std::string& source = "") const;

    // A scalar property's values converted to T. Throws InputError when missing or a list.
    template <class T>
    std::vector<T> Column(const std::string& property, const std::string& source = "") const;
    // Adds (at the end) or replaces (in place) a scalar property stored as `type`; values.size() must be
    // count().
    template <class T>
    void SetColumn(const std::string& property, PlyType type, const std::vector<T>& values);

    // A list property's rows converted to int64 / written as `count_type` lengths and `type` values.
    std::vector<std::vector<int64_t>> ListColumn(const std::string& property,
                                                 const std::string& source = "") const;
    void SetListColumn(const std::string& property, PlyType count_type, PlyType type,
                       const std::vector<std::vector<int64_t>>& rows);

    void Remove(const std::string& property);
    // Appends a property as-is (used by readers and by code that carries unknown properties forward).
    void AddRaw(PlyProperty property);

  private:
    std::string name_;
    int64_t count_ = 0;
    std::vector<PlyProperty> properties_;
};

struct PlyFile {
    PlyFormat format = PlyFormat::kBinaryLittleEndian;  // as read; the writer takes its own argument
    std::vector<std::string> comments;                  // "comment …" lines, without the keyword
    std::vector<std::string> obj_info;
    std::vector<PlyElement> elements;
    std::string source;  // file name for messages

    bool HasElement(const std::string& name) const;
    // Throws InputError(source, "element 'NAME'", "missing").
    const PlyElement& Element(const std::string& name) const;
    PlyElement& Element(const std::string& name);
    PlyElement& AddElement(const std::string& name, int64_t count);
};

// Parses PLY bytes; errors (bad header, truncated body, absurd counts) are InputErrors naming `source`.
PlyFile ParsePly(std::string_view bytes, const std::string& source);
PlyFile ReadPly(const std::string& path);  // "-" = stdin
std::string SerializePly(const PlyFile& ply, PlyFormat format);
void WritePly(const std::string& path, const PlyFile& ply, PlyFormat format = PlyFormat::kBinaryLittleEndian);

}  // namespace gh::io
