#include "io/ply.h"

#include <locale.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <type_traits>
#include <unordered_set>
#include <utility>

#include "io/error.h"
#include "io/file.h"

namespace gh::io {
namespace {

// A header is a few hundred bytes in practice; the cap keeps a garbage file from being scanned as one.
constexpr size_t kMaxHeaderBytes = size_t{1} << 20;

struct TypeInfo {
    PlyType type;
    const char* name;   // canonical spelling, what the writer uses
    const char* alias;  // the sized spelling (int8 … float64) some writers use
    int size;
};

constexpr std::array<TypeInfo, 8> kTypes = {{
    {PlyType::kInt8, "char", "int8", 1},
    {PlyType::kUInt8, "uchar", "uint8", 1},
    {PlyType::kInt16, "short", "int16", 2},
    {PlyType::kUInt16, "ushort", "uint16", 2},
    {PlyType::kInt32, "int", "int32", 4},
    {PlyType::kUInt32, "uint", "uint32", 4},
    {PlyType::kFloat32, "float", "float32", 4},
    {PlyType::kFloat64, "double", "float64", 8},
}};

const TypeInfo& Info(PlyType type) {
    for (const TypeInfo& t : kTypes) {
        if (t.type == type) return t;
    }
    throw Error("invalid PlyType " + std::to_string(static_cast<int>(type)));
}

bool ParseTypeName(std::string_view s, PlyType* type) {
    for (const TypeInfo& t : kTypes) {
        if (s == t.name || s == t.alias) {
            *type = t.type;
            return true;
        }
    }
    return false;
}

bool IsFloatType(PlyType t) { return t == PlyType::kFloat32 || t == PlyType::kFloat64; }

// Calls f with a value-initialised object of the C++ type that stores `type`.
template <class F>
decltype(auto) VisitType(PlyType type, F&& f) {
    switch (type) {
        case PlyType::kInt8:
            return f(int8_t{});
        case PlyType::kUInt8:
            return f(uint8_t{});
        case PlyType::kInt16:
            return f(int16_t{});
        case PlyType::kUInt16:
            return f(uint16_t{});
        case PlyType::kInt32:
            return f(int32_t{});
        case PlyType::kUInt32:
            return f(uint32_t{});
        case PlyType::kFloat32:
            return f(float{});
        case PlyType::kFloat64:
            return f(double{});
    }
    throw Error("invalid PlyType " + std::to_string(static_cast<int>(type)));
}

constexpr bool HostIsLittleEndian() {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    return false;
#else
    return true;
#endif
}

std::string ElementField(const std::string& element) { return "element '" + element + "'"; }

std::string PropertyField(const std::string& element, const std::string& property) {
    return "element '" + element + "' property '" + property + "'";
}

// Names of the C++ types Column<T> converts to, for messages.
const char* CppTypeName(float) { return "float"; }
const char* CppTypeName(double) { return "double"; }
const char* CppTypeName(int8_t) { return "int8"; }
const char* CppTypeName(uint8_t) { return "uint8"; }
const char* CppTypeName(int16_t) { return "int16"; }
const char* CppTypeName(uint16_t) { return "uint16"; }
const char* CppTypeName(int32_t) { return "int32"; }
const char* CppTypeName(uint32_t) { return "uint32"; }
const char* CppTypeName(int64_t) { return "int64"; }
const char* CppTypeName(uint64_t) { return "uint64"; }

template <class T>
std::string ValueText(T v) {
    if constexpr (std::is_floating_point_v<T>) {
        char buf[64];
        auto res = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general,
                                 std::is_same_v<T, float> ? 9 : 17);
        return std::string(buf, res.ptr);
    } else {
        return std::to_string(v);
    }
}

// Converts between numeric types when the value is representable: float → integer needs a finite integral
// value in range, integer → integer a value in range. Anything → floating point always succeeds (IEEE
// rounding; double → float overflow gives ±inf, which callers that care check for).
template <class From, class To>
bool ConvertValue(From v, To* out) {
    if constexpr (std::is_floating_point_v<To>) {
        *out = static_cast<To>(v);
        return true;
    } else if constexpr (std::is_floating_point_v<From>) {
        if (!std::isfinite(v) || v != std::trunc(v)) return false;
        // Exclusive upper / inclusive lower bounds as powers of two, exact in double.
        const double hi = std::ldexp(1.0, std::numeric_limits<To>::digits);
        const double lo = std::is_signed_v<To> ? -hi : 0.0;
        const double d = static_cast<double>(v);
        if (!(d >= lo && d < hi)) return false;
        *out = static_cast<To>(v);
        return true;
    } else {
        // Each check is compiled only where it can fail, which also keeps -Wtype-limits quiet.
        if constexpr (std::is_signed_v<From> == std::is_signed_v<To>) {
            if constexpr (sizeof(From) > sizeof(To)) {
                if (v < std::numeric_limits<To>::min() || v > std::numeric_limits<To>::max()) return false;
            }
        } else if constexpr (std::is_signed_v<From>) {
            if (v < 0) return false;
            if constexpr (sizeof(From) > sizeof(To)) {
                if (static_cast<std::make_unsigned_t<From>>(v) > std::numeric_limits<To>::max()) return false;
            }
        } else {
            if constexpr (sizeof(From) >= sizeof(To)) {
                if (v > static_cast<std::make_unsigned_t<To>>(std::numeric_limits<To>::max())) return false;
            }
        }
        *out = static_cast<To>(v);
        return true;
    }
}

template <class T>
T LoadValue(const uint8_t* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}

template <class T>
void StoreValue(uint8_t* p, T v) {
    std::memcpy(p, &v, sizeof(T));
}

// Copies one value of `size` bytes, reversing the byte order when kSwap.
template <bool kSwap>
inline void CopyValue(uint8_t* dst, const uint8_t* src, int size) {
    switch (size) {
        case 1:
            *dst = *src;
            return;
        case 2: {
            uint16_t v;
            std::memcpy(&v, src, 2);
            if (kSwap) v = __builtin_bswap16(v);
            std::memcpy(dst, &v, 2);
            return;
        }
        case 4: {
            uint32_t v;
            std::memcpy(&v, src, 4);
            if (kSwap) v = __builtin_bswap32(v);
            std::memcpy(dst, &v, 4);
            return;
        }
        default: {
            uint64_t v;
            std::memcpy(&v, src, 8);
            if (kSwap) v = __builtin_bswap64(v);
            std::memcpy(dst, &v, 8);
            return;
        }
    }
}

void CopyValue(uint8_t* dst, const uint8_t* src, int size, bool swap) {
    if (swap) {
        CopyValue<true>(dst, src, size);
    } else {
        CopyValue<false>(dst, src, size);
    }
}

// Moves `rows` values of kSize bytes between a strided buffer (a PLY row table) and a packed column.
template <int kSize, bool kSwap, bool kGather>
void StridedCopy(uint8_t* packed, uint8_t* strided, size_t stride, size_t rows) {
    for (size_t r = 0; r < rows; ++r, packed += kSize, strided += stride) {
        if constexpr (kGather) {
            CopyValue<kSwap>(packed, strided, kSize);
        } else {
            CopyValue<kSwap>(strided, packed, kSize);
        }
    }
}

// Transposes fixed-size rows to columns (kGather) or back, through a per-property offset table. Rows go in
// blocks that stay in cache, and each (block, property) pair is one tight loop with the size known at compile
// time: no per-value dispatch.
template <bool kSwap, bool kGather>
void TransposeRows(std::vector<uint8_t*>& columns, const std::vector<int>& sizes, uint8_t* table,
                   size_t row_size, size_t count) {
    std::vector<size_t> offsets(sizes.size());
    for (size_t i = 1; i < sizes.size(); ++i) offsets[i] = offsets[i - 1] + sizes[i - 1];
    const size_t block = std::max<size_t>(1, (size_t{1} << 15) / row_size);
    for (size_t r0 = 0; r0 < count; r0 += block) {
        const size_t rows = std::min(block, count - r0);
        uint8_t* base = table + r0 * row_size;
        for (size_t i = 0; i < columns.size(); ++i) {
            uint8_t* strided = base + offsets[i];
            switch (sizes[i]) {
                case 1:
                    StridedCopy<1, kSwap, kGather>(columns[i], strided, row_size, rows);
                    break;
                case 2:
                    StridedCopy<2, kSwap, kGather>(columns[i], strided, row_size, rows);
                    break;
                case 4:
                    StridedCopy<4, kSwap, kGather>(columns[i], strided, row_size, rows);
                    break;
                default:
                    StridedCopy<8, kSwap, kGather>(columns[i], strided, row_size, rows);
                    break;
            }
            columns[i] += rows * sizes[i];
        }
    }
}

// A list length read from the body, as int64; false when negative or beyond int64 (uint32 always fits).
bool ListLength(const uint8_t* native, PlyType count_type, int64_t* len) {
    return VisitType(count_type, [&](auto tag) -> bool {
        using C = decltype(tag);
        return ConvertValue(LoadValue<C>(native), len) && *len >= 0;
    });
}

void CheckName(const std::string& name, const char* what) {
    if (name.empty()) throw Error(std::string("PLY writer: empty ") + what + " name");
    for (char c : name) {
        if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f') {
            throw Error(std::string("PLY writer: ") + what + " name '" + name + "' contains whitespace");
        }
    }
}

void CheckHeaderText(const std::string& text, const char* what) {
    if (text.find('\n') != std::string::npos || (!text.empty() && text.back() == '\r')) {
        throw Error(std::string("PLY writer: ") + what + " contains a line break");
    }
}

// ---- Header -----------------------------------------------------------------------------------------------

struct ElementSpec {
    std::string name;
    int64_t count = 0;
    std::vector<PlyProperty> properties;  // data left empty until the body is read
};

struct Header {
    PlyFormat format = PlyFormat::kBinaryLittleEndian;
    std::vector<std::string> comments;
    std::vector<std::string> obj_info;
    std::vector<ElementSpec> elements;
    size_t body_offset = 0;
};

bool IsHeaderSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::vector<std::string_view> SplitHeaderLine(std::string_view line) {
    std::vector<std::string_view> tokens;
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && IsHeaderSpace(line[i])) ++i;
        size_t start = i;
        while (i < line.size() && !IsHeaderSpace(line[i])) ++i;
        if (i > start) tokens.push_back(line.substr(start, i - start));
    }
    return tokens;
}

// The text after a "comment" / "obj_info" keyword, less the one separating blank.
std::string RestOfLine(std::string_view line, std::string_view keyword) {
    size_t start = line.find(keyword) + keyword.size();
    if (start < line.size() && (line[start] == ' ' || line[start] == '\t')) ++start;
    return std::string(line.substr(std::min(start, line.size())));
}

Header ParseHeader(std::string_view bytes, const std::string& source) {
    Header header;
    std::unordered_set<std::string> element_names, property_names;
    bool have_format = false;
    size_t pos = 0;
    int line_no = 0;
    while (true) {
        size_t nl = bytes.find('\n', pos);
        if (nl == std::string_view::npos || nl >= kMaxHeaderBytes) {
            if (line_no == 0) throw InputError(source, "", "not a PLY file (no 'ply' magic line)");
            if (nl == std::string_view::npos && bytes.size() < kMaxHeaderBytes) {
                throw InputError(source, "header", "has no end_header");
            }
            throw InputError(source, "header", "is longer than 1 MB without end_header");
        }
        std::string_view line = bytes.substr(pos, nl - pos);
        while (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        pos = nl + 1;
        ++line_no;
        const std::string line_text = "line " + std::to_string(line_no) + ": ";
        auto fail = [&](const std::string& why) { throw InputError(source, "header", line_text + why); };
        if (line_no == 1) {
            const std::vector<std::string_view> magic = SplitHeaderLine(line);
            if (magic.size() != 1 || magic[0] != "ply" || line[0] != 'p') {
                throw InputError(source, "", "not a PLY file (no 'ply' magic line)");
            }
            continue;
        }
        std::vector<std::string_view> tok = SplitHeaderLine(line);
        if (tok.empty()) continue;
        const std::string_view kw = tok[0];
        if (kw == "comment") {
            header.comments.push_back(RestOfLine(line, kw));
        } else if (kw == "obj_info") {
            header.obj_info.push_back(RestOfLine(line, kw));
        } else if (kw == "format") {
            if (have_format) fail("second format line");
            if (tok.size() != 3) fail("expected 'format <type> 1.0'");
            if (tok[1] == "ascii") {
                header.format = PlyFormat::kAscii;
            } else if (tok[1] == "binary_little_endian") {
                header.format = PlyFormat::kBinaryLittleEndian;
            } else if (tok[1] == "binary_big_endian") {
                header.format = PlyFormat::kBinaryBigEndian;
            } else {
                fail("unknown format '" + std::string(tok[1]) + "'");
            }
            if (tok[2] != "1.0" && tok[2] != "1") {
                fail("unsupported version '" + std::string(tok[2]) + "', expected 1.0");
            }
            have_format = true;
        } else if (kw == "element") {
            if (tok.size() != 3) fail("expected 'element <name> <count>'");
            ElementSpec el;
            el.name = std::string(tok[1]);
            auto res = std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), el.count);
            if (res.ec != std::errc() || res.ptr != tok[2].data() + tok[2].size() || el.count < 0) {
                throw InputError(source, ElementField(el.name),
                                 "has a bad count '" + std::string(tok[2]) + "'");
            }
            // Hash sets keep a header of many thousands of names linear.
            if (!element_names.insert(el.name).second) {
                throw InputError(source, ElementField(el.name), "is declared twice");
            }
            header.elements.push_back(std::move(el));
            property_names.clear();
        } else if (kw == "property") {
            if (header.elements.empty()) fail("property before any element");
            ElementSpec& el = header.elements.back();
            PlyProperty prop;
            if (tok.size() >= 2 && tok[1] == "list") {
                if (tok.size() != 5) fail("expected 'property list <count type> <type> <name>'");
                prop.is_list = true;
                prop.name = std::string(tok[4]);
                if (!ParseTypeName(tok[2], &prop.count_type)) {
                    throw InputError(source, PropertyField(el.name, prop.name),
                                     "has unknown type '" + std::string(tok[2]) + "'");
                }
                if (IsFloatType(prop.count_type)) {
                    throw InputError(
                        source, PropertyField(el.name, prop.name),
                        "has list length type '" + std::string(tok[2]) + "', expected an integer type");
                }
                if (!ParseTypeName(tok[3], &prop.type)) {
                    throw InputError(source, PropertyField(el.name, prop.name),
                                     "has unknown type '" + std::string(tok[3]) + "'");
                }
            } else {
                if (tok.size() != 3) fail("expected 'property <type> <name>'");
                prop.name = std::string(tok[2]);
                if (!ParseTypeName(tok[1], &prop.type)) {
                    throw InputError(source, PropertyField(el.name, prop.name),
                                     "has unknown type '" + std::string(tok[1]) + "'");
                }
            }
            if (!property_names.insert(prop.name).second) {
                throw InputError(source, PropertyField(el.name, prop.name), "is declared twice");
            }
            el.properties.push_back(std::move(prop));
        } else if (kw == "end_header") {
            if (tok.size() != 1) fail("unexpected text after end_header");
            if (!have_format) throw InputError(source, "header", "has no format line");
            header.body_offset = pos;
            return header;
        } else {
            fail("unknown keyword '" + std::string(kw) + "'");
        }
    }
}

[[noreturn]] void ThrowTruncated(const std::string& source, const ElementSpec& el, int64_t row,
                                 const std::string& detail = "") {
    throw InputError(source, "",
                     "truncated: element '" + el.name + "' row " + std::to_string(row) + " of " +
                         std::to_string(el.count) + detail);
}

// ---- Binary body ------------------------------------------------------------------------------------------

// Rows without lists have one size: transpose the row table into columns.
void ReadFixedRows(ElementSpec& el, const uint8_t* src, size_t row_size, bool swap) {
    std::vector<uint8_t*> columns;
    std::vector<int> sizes;
    for (PlyProperty& p : el.properties) {
        sizes.push_back(PlyTypeSize(p.type));
        p.data.resize(static_cast<size_t>(el.count) * sizes.back());
        columns.push_back(p.data.data());
    }
    // The table is only read when gathering.
    uint8_t* table = const_cast<uint8_t*>(src);
    const size_t count = static_cast<size_t>(el.count);
    if (swap) {
        TransposeRows<true, true>(columns, sizes, table, row_size, count);
    } else {
        TransposeRows<false, true>(columns, sizes, table, row_size, count);
    }
}

void ReadBinaryElement(ElementSpec& el, const uint8_t*& p, const uint8_t* end, bool swap,
                       const std::string& source) {
    if (el.properties.empty() || el.count == 0) return;
    size_t min_row = 0;
    bool has_list = false;
    for (const PlyProperty& prop : el.properties) {
        min_row += PlyTypeSize(prop.is_list ? prop.count_type : prop.type);
        has_list |= prop.is_list;
    }
    const size_t remaining = static_cast<size_t>(end - p);
    const uint64_t max_rows = remaining / min_row;
    if (!has_list) {
        // Checked before anything is allocated, so a huge declared count on a small file fails at once.
        if (static_cast<uint64_t>(el.count) > max_rows) {
            ThrowTruncated(source, el, static_cast<int64_t>(max_rows));
        }
        ReadFixedRows(el, p, min_row, swap);
        p += static_cast<size_t>(el.count) * min_row;
        return;
    }
    // Rows of varying size: reserve only what the remaining bytes could hold, so memory follows the data, not
    // the declared count; a count the data cannot back ends in a truncation error at the first missing row.
    const size_t reserve_rows = static_cast<size_t>(std::min<uint64_t>(el.count, max_rows));
    for (PlyProperty& prop : el.properties) {
        if (prop.is_list) {
            prop.list_offsets.reserve(reserve_rows + 1);
            prop.list_offsets.push_back(0);
        } else {
            prop.data.reserve(reserve_rows * PlyTypeSize(prop.type));
        }
    }
    for (int64_t r = 0; r < el.count; ++r) {
        for (PlyProperty& prop : el.properties) {
            const int size = PlyTypeSize(prop.type);
            if (!prop.is_list) {
                if (end - p < size) ThrowTruncated(source, el, r);
                const size_t at = prop.data.size();
                prop.data.resize(at + size);
                CopyValue(prop.data.data() + at, p, size, swap);
                p += size;
                continue;
            }
            const int count_size = PlyTypeSize(prop.count_type);
            if (end - p < count_size) ThrowTruncated(source, el, r);
            uint8_t native[8];
            CopyValue(native, p, count_size, swap);
            p += count_size;
            int64_t len = 0;
            if (!ListLength(native, prop.count_type, &len)) {
                throw InputError(source, PropertyField(el.name, prop.name),
                                 "row " + std::to_string(r) + ": negative list length");
            }
            if (static_cast<uint64_t>(len) > static_cast<uint64_t>(end - p) / size) {
                ThrowTruncated(source, el, r,
                               " (list '" + prop.name + "' of length " + std::to_string(len) + ")");
            }
            const size_t at = prop.data.size();
            prop.data.resize(at + static_cast<size_t>(len) * size);
            uint8_t* dst = prop.data.data() + at;
            for (int64_t i = 0; i < len; ++i, dst += size, p += size) CopyValue(dst, p, size, swap);
            prop.list_offsets.push_back(prop.list_offsets.back() + len);
        }
    }
}

// ---- Ascii body -------------------------------------------------------------------------------------------

bool IsAsciiSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Yields the body's non-blank lines one by one, split into tokens.
class AsciiLines {
  public:
    explicit AsciiLines(std::string_view body) : body_(body) {}

    bool Next(std::vector<std::string_view>* tokens) {
        while (pos_ < body_.size()) {
            size_t nl = body_.find('\n', pos_);
            if (nl == std::string_view::npos) nl = body_.size();
            std::string_view line = body_.substr(pos_, nl - pos_);
            pos_ = nl + 1;
            tokens->clear();
            size_t i = 0;
            while (i < line.size()) {
                while (i < line.size() && IsAsciiSpace(line[i])) ++i;
                size_t start = i;
                while (i < line.size() && !IsAsciiSpace(line[i])) ++i;
                if (i > start) tokens->push_back(line.substr(start, i - start));
            }
            if (!tokens->empty()) return true;
        }
        return false;
    }

    bool AtEnd() {
        while (pos_ < body_.size() && (IsAsciiSpace(body_[pos_]) || body_[pos_] == '\n')) ++pos_;
        return pos_ >= body_.size();
    }

    size_t remaining() const { return pos_ < body_.size() ? body_.size() - pos_ : 0; }

  private:
    std::string_view body_;
    size_t pos_ = 0;
};

locale_t CLocale() {
    static locale_t loc = newlocale(LC_ALL_MASK, "C", static_cast<locale_t>(nullptr));
    return loc;
}

// Parses one ascii token as T: integers must be integers in range, floats are correctly rounded to T itself
// (so a float printed with %.9g reads back bit for bit); nan and inf are accepted, finite overflow is not.
template <class T>
bool ParseToken(std::string_view tok, T* out) {
    if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
    if (tok.empty() || tok[0] == '+') return false;
    const char* first = tok.data();
    const char* last = tok.data() + tok.size();
    if constexpr (std::is_floating_point_v<T>) {
        auto res = std::from_chars(first, last, *out);
        if (res.ptr != last) return false;
        if (res.ec == std::errc()) return true;
        if (res.ec != std::errc::result_out_of_range) return false;
        // Out of range is either an overflow (rejected) or an underflow to a subnormal or zero (kept).
        std::string copy(tok);
        T v;
        if constexpr (std::is_same_v<T, float>) {
            v = strtof_l(copy.c_str(), nullptr, CLocale());
        } else {
            v = strtod_l(copy.c_str(), nullptr, CLocale());
        }
        if (std::isinf(v)) return false;
        *out = v;
        return true;
    } else {
        int64_t wide;
        auto res = std::from_chars(first, last, wide);
        if (res.ec != std::errc() || res.ptr != last) return false;
        return ConvertValue(wide, out);
    }
}

[[noreturn]] void ThrowBadValue(const std::string& source, const ElementSpec& el, const PlyProperty& prop,
                                int64_t row, std::string_view text, PlyType type) {
    throw InputError(source, PropertyField(el.name, prop.name),
                     "row " + std::to_string(row) + ": '" + std::string(text.substr(0, 40)) +
                         "' is not a valid " + PlyTypeName(type));
}

// Parses one token as `type` and appends its native bytes to `dst`.
void AppendToken(std::string_view text, PlyType type, std::vector<uint8_t>& dst, const std::string& source,
                 const ElementSpec& el, const PlyProperty& prop, int64_t row) {
    VisitType(type, [&](auto tag) {
        using T = decltype(tag);
        T v{};
        if (!ParseToken(text, &v)) ThrowBadValue(source, el, prop, row, text, type);
        const size_t at = dst.size();
        dst.resize(at + sizeof(T));
        StoreValue(dst.data() + at, v);
    });
}

void ReadAsciiElement(ElementSpec& el, AsciiLines& lines, const std::string& source) {
    if (el.properties.empty() || el.count == 0) return;
    // Each row needs at least one character and one separator per property: bounds what may be reserved.
    const size_t min_row = 2 * el.properties.size();
    const size_t reserve_rows =
        static_cast<size_t>(std::min<uint64_t>(el.count, lines.remaining() / min_row + 1));
    for (PlyProperty& prop : el.properties) {
        if (prop.is_list) {
            prop.list_offsets.reserve(reserve_rows + 1);
            prop.list_offsets.push_back(0);
        } else {
            prop.data.reserve(reserve_rows * PlyTypeSize(prop.type));
        }
    }
    std::vector<std::string_view> tok;
    for (int64_t r = 0; r < el.count; ++r) {
        if (!lines.Next(&tok)) ThrowTruncated(source, el, r);
        size_t t = 0;
        // A short line at the very end of the file is a truncation; one followed by more rows is malformed.
        auto short_row = [&]() {
            if (lines.AtEnd()) ThrowTruncated(source, el, r);
            throw InputError(source, ElementField(el.name),
                             "row " + std::to_string(r) + ": too few values on the line (" +
                                 std::to_string(tok.size()) + ")");
        };
        for (PlyProperty& prop : el.properties) {
            if (t >= tok.size()) short_row();
            if (!prop.is_list) {
                AppendToken(tok[t++], prop.type, prop.data, source, el, prop, r);
                continue;
            }
            int64_t len = 0;
            VisitType(prop.count_type, [&](auto tag) {
                using C = decltype(tag);
                C c{};
                if (!ParseToken(tok[t], &c)) ThrowBadValue(source, el, prop, r, tok[t], prop.count_type);
                if (!ConvertValue(c, &len) || len < 0) {
                    throw InputError(source, PropertyField(el.name, prop.name),
                                     "row " + std::to_string(r) + ": negative list length");
                }
            });
            ++t;
            if (static_cast<uint64_t>(len) > tok.size() - t) short_row();
            for (int64_t i = 0; i < len; ++i) {
                AppendToken(tok[t++], prop.type, prop.data, source, el, prop, r);
            }
            prop.list_offsets.push_back(prop.list_offsets.back() + len);
        }
        if (t != tok.size()) {
            throw InputError(source, ElementField(el.name),
                             "row " + std::to_string(r) + ": " + std::to_string(tok.size()) +
                                 " values on the line, expected " + std::to_string(t));
        }
    }
}

// ---- Writer -----------------------------------------------------------------------------------------------

void AppendHeader(std::string& out, const PlyFile& ply, PlyFormat format) {
    out += "ply\nformat ";
    out += format == PlyFormat::kAscii                ? "ascii"
           : format == PlyFormat::kBinaryLittleEndian ? "binary_little_endian"
                                                      : "binary_big_endian";
    out += " 1.0\n";
    for (const std::string& c : ply.comments) {
        CheckHeaderText(c, "comment");
        out += "comment " + c + "\n";
    }
    for (const std::string& c : ply.obj_info) {
        CheckHeaderText(c, "obj_info");
        out += "obj_info " + c + "\n";
    }
    for (const PlyElement& el : ply.elements) {
        CheckName(el.name(), "element");
        out += "element " + el.name() + " " + std::to_string(el.count()) + "\n";
        for (const PlyProperty& p : el.properties()) {
            CheckName(p.name, "property");
            if (p.is_list) {
                out += "property list " + PlyTypeName(p.count_type) + " " + PlyTypeName(p.type) + " " +
                       p.name + "\n";
            } else {
                out += "property " + PlyTypeName(p.type) + " " + p.name + "\n";
            }
        }
    }
    out += "end_header\n";
}

// A list's length in its declared count type; throws when it does not fit (e.g. 300 items with a uchar
// count).
template <class C>
C ListLengthAs(const PlyElement& el, const PlyProperty& p, int64_t row, int64_t len) {
    C c;
    if (!ConvertValue(len, &c)) {
        throw Error("PLY writer: " + PropertyField(el.name(), p.name) + ": row " + std::to_string(row) +
                    ": list length " + std::to_string(len) + " does not fit in " + PlyTypeName(p.count_type));
    }
    return c;
}

void AppendBinaryElement(std::string& out, const PlyElement& el, bool swap) {
    if (el.properties().empty() || el.count() == 0) return;
    size_t row_size = 0;
    bool has_list = false;
    for (const PlyProperty& p : el.properties()) {
        row_size += PlyTypeSize(p.type);
        has_list |= p.is_list;
    }
    if (!has_list) {
        const size_t at = out.size();
        out.resize(at + static_cast<size_t>(el.count()) * row_size);
        uint8_t* table = reinterpret_cast<uint8_t*>(out.data() + at);
        std::vector<uint8_t*> columns;
        std::vector<int> sizes;
        for (const PlyProperty& p : el.properties()) {
            // Only read when scattering into the table.
            columns.push_back(const_cast<uint8_t*>(p.data.data()));
            sizes.push_back(PlyTypeSize(p.type));
        }
        const size_t count = static_cast<size_t>(el.count());
        if (swap) {
            TransposeRows<true, false>(columns, sizes, table, row_size, count);
        } else {
            TransposeRows<false, false>(columns, sizes, table, row_size, count);
        }
        return;
    }
    uint8_t buf[8];
    for (int64_t r = 0; r < el.count(); ++r) {
        for (const PlyProperty& p : el.properties()) {
            const int size = PlyTypeSize(p.type);
            if (!p.is_list) {
                CopyValue(buf, p.data.data() + static_cast<size_t>(r) * size, size, swap);
                out.append(reinterpret_cast<const char*>(buf), size);
                continue;
            }
            const int64_t first = p.list_offsets[r];
            const int64_t len = p.list_offsets[r + 1] - first;
            VisitType(p.count_type, [&](auto tag) {
                using C = decltype(tag);
                StoreValue(buf, ListLengthAs<C>(el, p, r, len));
            });
            const int count_size = PlyTypeSize(p.count_type);
            if (swap) CopyValue<true>(buf, buf, count_size);
            out.append(reinterpret_cast<const char*>(buf), count_size);
            const uint8_t* src = p.data.data() + static_cast<size_t>(first) * size;
            for (int64_t i = 0; i < len; ++i, src += size) {
                CopyValue(buf, src, size, swap);
                out.append(reinterpret_cast<const char*>(buf), size);
            }
        }
    }
}

void AppendAsciiValue(std::string& out, PlyType type, const uint8_t* src) {
    char buf[64];
    char* end = VisitType(type, [&](auto tag) -> char* {
        using T = decltype(tag);
        const T v = LoadValue<T>(src);
        if constexpr (std::is_floating_point_v<T>) {
            // Round-trip precision (%.9g / %.17g), locale-independent.
            return std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general,
                                 std::is_same_v<T, float> ? 9 : 17)
                .ptr;
        } else {
            return std::to_chars(buf, buf + sizeof(buf), v).ptr;
        }
    });
    out.append(buf, end);
}

void AppendAsciiElement(std::string& out, const PlyElement& el) {
    if (el.properties().empty()) return;
    for (int64_t r = 0; r < el.count(); ++r) {
        bool first_value = true;
        auto sep = [&]() {
            if (!first_value) out += ' ';
            first_value = false;
        };
        for (const PlyProperty& p : el.properties()) {
            const int size = PlyTypeSize(p.type);
            if (!p.is_list) {
                sep();
                AppendAsciiValue(out, p.type, p.data.data() + static_cast<size_t>(r) * size);
                continue;
            }
            const int64_t first = p.list_offsets[r];
            const int64_t len = p.list_offsets[r + 1] - first;
            VisitType(p.count_type, [&](auto tag) { ListLengthAs<decltype(tag)>(el, p, r, len); });
            sep();
            out += std::to_string(len);
            for (int64_t i = 0; i < len; ++i) {
                out += ' ';
                AppendAsciiValue(out, p.type, p.data.data() + static_cast<size_t>(first + i) * size);
            }
        }
        out += '\n';
    }
}

void CheckProperty(const PlyProperty& p, int64_t count, const std::string& element) {
    const size_t size = static_cast<size_t>(PlyTypeSize(p.type));
    if (!p.is_list) {
        if (p.data.size() != static_cast<size_t>(count) * size) {
            throw Error("PLY: " + PropertyField(element, p.name) + ": " + std::to_string(p.data.size()) +
                        " bytes of data, expected " + std::to_string(count) + " × " + std::to_string(size));
        }
        return;
    }
    PlyTypeSize(p.count_type);
    if (IsFloatType(p.count_type)) {
        throw Error("PLY: " + PropertyField(element, p.name) + ": list length type must be an integer type");
    }
    if (p.list_offsets.size() != static_cast<size_t>(count) + 1 || p.list_offsets[0] != 0) {
        throw Error("PLY: " + PropertyField(element, p.name) +
                    ": list_offsets must hold count + 1 entries from 0");
    }
    for (size_t i = 1; i < p.list_offsets.size(); ++i) {
        if (p.list_offsets[i] < p.list_offsets[i - 1]) {
            throw Error("PLY: " + PropertyField(element, p.name) + ": list_offsets decrease at row " +
                        std::to_string(i - 1));
        }
    }
    if (p.data.size() != static_cast<size_t>(p.list_offsets.back()) * size) {
        throw Error("PLY: " + PropertyField(element, p.name) +
                    ": list data size does not match list_offsets");
    }
}

}  // namespace

int PlyTypeSize(PlyType type) { return Info(type).size; }

std::string PlyTypeName(PlyType type) { return Info(type).name; }

// ---- PlyElement -------------------------------------------------------------------------------------------

bool PlyElement::Has(const std::string& property) const {
    for (const PlyProperty& p : properties_) {
        if (p.name == property) return true;
    }
    return false;
}

const PlyProperty& PlyElement::Property(const std::string& property, const std::string& source) const {
    for (const PlyProperty& p : properties_) {
        if (p.name == property) return p;
    }
    throw InputError(source, PropertyField(name_, property), "is missing");
}

template <class T>
std::vector<T> PlyElement::Column(const std::string& property, const std::string& source) const {
    const PlyProperty& p = Property(property, source);
    if (p.is_list) throw InputError(source, PropertyField(name_, property), "is a list, expected a scalar");
    std::vector<T> out(static_cast<size_t>(count_));
    VisitType(p.type, [&](auto tag) {
        using S = decltype(tag);
        if constexpr (std::is_same_v<S, T>) {
            if (!out.empty()) std::memcpy(out.data(), p.data.data(), out.size() * sizeof(T));
        } else {
            const uint8_t* src = p.data.data();
            for (size_t i = 0; i < out.size(); ++i, src += sizeof(S)) {
                const S v = LoadValue<S>(src);
                if (!ConvertValue(v, &out[i])) {
                    throw InputError(source, PropertyField(name_, property),
                                     "row " + std::to_string(i) + ": value " + ValueText(v) +
                                         " does not fit in " + CppTypeName(T{}));
                }
            }
        }
    });
    return out;
}

template <class T>
void PlyElement::SetColumn(const std::string& property, PlyType type, const std::vector<T>& values) {
    if (static_cast<int64_t>(values.size()) != count_) {
        throw Error("PLY: " + PropertyField(name_, property) + ": " + std::to_string(values.size()) +
                    " values for an element of " + std::to_string(count_));
    }
    PlyProperty prop;
    prop.name = property;
    prop.type = type;
    prop.data.resize(values.size() * PlyTypeSize(type));
    VisitType(type, [&](auto tag) {
        using S = decltype(tag);
        if constexpr (std::is_same_v<S, T>) {
            if (!values.empty()) std::memcpy(prop.data.data(), values.data(), values.size() * sizeof(T));
        } else {
            uint8_t* dst = prop.data.data();
            for (size_t i = 0; i < values.size(); ++i, dst += sizeof(S)) {
                S v;
                if (!ConvertValue(values[i], &v)) {
                    throw Error("PLY: " + PropertyField(name_, property) + ": row " + std::to_string(i) +
                                ": value " + ValueText(values[i]) + " does not fit in " + PlyTypeName(type));
                }
                StoreValue(dst, v);
            }
        }
    });
    for (PlyProperty& p : properties_) {
        if (p.name == property) {
            p = std::move(prop);
            return;
        }
    }
    properties_.push_back(std::move(prop));
}

std::vector<std::vector<int64_t>> PlyElement::ListColumn(const std::string& property,
                                                         const std::string& source) const {
    const PlyProperty& p = Property(property, source);
    if (!p.is_list) throw InputError(source, PropertyField(name_, property), "is a scalar, expected a list");
    std::vector<std::vector<int64_t>> rows(static_cast<size_t>(count_));
    VisitType(p.type, [&](auto tag) {
        using S = decltype(tag);
        for (size_t r = 0; r < rows.size(); ++r) {
            const int64_t first = p.list_offsets[r];
            const int64_t len = p.list_offsets[r + 1] - first;
            rows[r].resize(static_cast<size_t>(len));
            const uint8_t* src = p.data.data() + static_cast<size_t>(first) * sizeof(S);
            for (int64_t i = 0; i < len; ++i, src += sizeof(S)) {
                const S v = LoadValue<S>(src);
                if (!ConvertValue(v, &rows[r][i])) {
                    throw InputError(
                        source, PropertyField(name_, property),
                        "row " + std::to_string(r) + ": value " + ValueText(v) + " is not an integer");
                }
            }
        }
    });
    return rows;
}

void PlyElement::SetListColumn(const std::string& property, PlyType count_type, PlyType type,
                               const std::vector<std::vector<int64_t>>& rows) {
    if (static_cast<int64_t>(rows.size()) != count_) {
        throw Error("PLY: " + PropertyField(name_, property) + ": " + std::to_string(rows.size()) +
                    " rows for an element of " + std::to_string(count_));
    }
    if (IsFloatType(count_type)) {
        throw Error("PLY: " + PropertyField(name_, property) + ": list length type must be an integer type");
    }
    PlyProperty prop;
    prop.name = property;
    prop.type = type;
    prop.is_list = true;
    prop.count_type = count_type;
    prop.list_offsets.reserve(rows.size() + 1);
    prop.list_offsets.push_back(0);
    const int size = PlyTypeSize(type);
    VisitType(count_type, [&](auto count_tag) {
        using C = decltype(count_tag);
        VisitType(type, [&](auto tag) {
            using S = decltype(tag);
            for (size_t r = 0; r < rows.size(); ++r) {
                C c;
                if (!ConvertValue(static_cast<int64_t>(rows[r].size()), &c)) {
                    throw Error("PLY: " + PropertyField(name_, property) + ": row " + std::to_string(r) +
                                ": list length " + std::to_string(rows[r].size()) + " does not fit in " +
                                PlyTypeName(count_type));
                }
                const size_t at = prop.data.size();
                prop.data.resize(at + rows[r].size() * size);
                uint8_t* dst = prop.data.data() + at;
                for (int64_t v : rows[r]) {
                    S s;
                    if (!ConvertValue(v, &s)) {
                        throw Error("PLY: " + PropertyField(name_, property) + ": row " + std::to_string(r) +
                                    ": value " + std::to_string(v) + " does not fit in " + PlyTypeName(type));
                    }
                    StoreValue(dst, s);
                    dst += size;
                }
                prop.list_offsets.push_back(prop.list_offsets.back() + static_cast<int64_t>(rows[r].size()));
            }
        });
    });
    for (PlyProperty& p : properties_) {
        if (p.name == property) {
            p = std::move(prop);
            return;
        }
    }
    properties_.push_back(std::move(prop));
}

void PlyElement::Remove(const std::string& property) {
    for (auto it = properties_.begin(); it != properties_.end(); ++it) {
        if (it->name == property) {
            properties_.erase(it);
            return;
        }
    }
}

void PlyElement::AddRaw(PlyProperty property) {
    // Constant time (no search for a duplicate name), so that readers stay linear in the number of
    // properties; SerializePly rejects duplicates.
    CheckProperty(property, count_, name_);
    properties_.push_back(std::move(property));
}

// ---- PlyFile ----------------------------------------------------------------------------------------------

bool PlyFile::HasElement(const std::string& name) const {
    for (const PlyElement& e : elements) {
        if (e.name() == name) return true;
    }
    return false;
}

const PlyElement& PlyFile::Element(const std::string& name) const {
    for (const PlyElement& e : elements) {
        if (e.name() == name) return e;
    }
    throw InputError(source, ElementField(name), "is missing");
}

PlyElement& PlyFile::Element(const std::string& name) {
    return const_cast<PlyElement&>(static_cast<const PlyFile&>(*this).Element(name));
}

PlyElement& PlyFile::AddElement(const std::string& name, int64_t count) {
    if (HasElement(name)) throw Error("PLY: " + ElementField(name) + ": already present");
    if (count < 0) throw Error("PLY: " + ElementField(name) + ": negative count");
    elements.emplace_back(name, count);
    return elements.back();
}

// ---- Reading and writing ----------------------------------------------------------------------------------

PlyFile ParsePly(std::string_view bytes, const std::string& source) {
    Header header = ParseHeader(bytes, source);
    PlyFile ply;
    ply.format = header.format;
    ply.comments = std::move(header.comments);
    ply.obj_info = std::move(header.obj_info);
    ply.source = source;
    std::string_view body = bytes.substr(header.body_offset);
    if (header.format == PlyFormat::kAscii) {
        AsciiLines lines(body);
        for (ElementSpec& el : header.elements) ReadAsciiElement(el, lines, source);
    } else {
        const bool swap = (header.format == PlyFormat::kBinaryLittleEndian) != HostIsLittleEndian();
        const uint8_t* p = reinterpret_cast<const uint8_t*>(body.data());
        const uint8_t* end = p + body.size();
        for (ElementSpec& el : header.elements) ReadBinaryElement(el, p, end, swap, source);
    }
    // Trailing bytes after the last element are ignored, as other readers do.
    ply.elements.reserve(header.elements.size());
    for (ElementSpec& spec : header.elements) {
        // Names are already known to be unique: no AddElement search.
        PlyElement& el = ply.elements.emplace_back(spec.name, spec.count);
        for (PlyProperty& prop : spec.properties) {
            if (prop.is_list && prop.list_offsets.empty()) prop.list_offsets.push_back(0);  // count 0
            el.AddRaw(std::move(prop));
        }
    }
    return ply;
}

PlyFile ReadPly(const std::string& path) { return ParsePly(ReadFileBytes(path), path); }

std::string SerializePly(const PlyFile& ply, PlyFormat format) {
    std::unordered_set<std::string> element_names;
    for (const PlyElement& el : ply.elements) {
        if (!element_names.insert(el.name()).second) {
            throw Error("PLY writer: " + ElementField(el.name()) + " appears twice");
        }
        std::unordered_set<std::string> property_names;
        for (const PlyProperty& p : el.properties()) {
            if (!property_names.insert(p.name).second) {
                throw Error("PLY writer: " + PropertyField(el.name(), p.name) + " appears twice");
            }
            CheckProperty(p, el.count(), el.name());
        }
    }
    std::string out;
    AppendHeader(out, ply, format);
    if (format == PlyFormat::kAscii) {
        for (const PlyElement& el : ply.elements) AppendAsciiElement(out, el);
    } else {
        const bool swap = (format == PlyFormat::kBinaryLittleEndian) != HostIsLittleEndian();
        for (const PlyElement& el : ply.elements) AppendBinaryElement(out, el, swap);
    }
    return out;
}

void WritePly(const std::string& path, const PlyFile& ply, PlyFormat format) {
    std::string bytes;
    try {
        bytes = SerializePly(ply, format);
    } catch (const Error& e) {
        throw Error(path + ": " + e.what());  // "out.ply: PLY writer: element 'vertex' …"
    }
    WriteFileAtomic(path, bytes);
}

#define GH_PLY_INSTANTIATE(T)                                                                    \
    template std::vector<T> PlyElement::Column<T>(const std::string&, const std::string&) const; \
    template void PlyElement::SetColumn<T>(const std::string&, PlyType, const std::vector<T>&);
GH_PLY_INSTANTIATE(int8_t)
GH_PLY_INSTANTIATE(uint8_t)
GH_PLY_INSTANTIATE(int16_t)
GH_PLY_INSTANTIATE(uint16_t)
GH_PLY_INSTANTIATE(int32_t)
GH_PLY_INSTANTIATE(uint32_t)
GH_PLY_INSTANTIATE(int64_t)
GH_PLY_INSTANTIATE(uint64_t)
GH_PLY_INSTANTIATE(float)
GH_PLY_INSTANTIATE(double)
#undef GH_PLY_INSTANTIATE

}  // namespace gh::io
