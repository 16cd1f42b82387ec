#include "store/snapshot_codec.hpp"

#include <bit>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace peridyn::server {

static_assert(std::endian::native == std::endian::little, "blobs are written little-endian");

namespace {

constexpr std::string_view kSnapshotMagic = "PDSNAP01";
constexpr std::string_view kBodyMagic = "PDBODY01";

class Writer {
public:
    template <class T>
    void put(const T& value) {
        auto p = reinterpret_cast<const std::byte*>(&value);
        out.insert(out.end(), p, p + sizeof(T));
    }
    template <class T>
    void put_array(const std::vector<T>& values) {
        auto p = reinterpret_cast<const std::byte*>(values.data());
        out.insert(out.end(), p, p + values.size() * sizeof(T));
    }
    void put_magic(std::string_view magic) {
        auto p = reinterpret_cast<const std::byte*>(magic.data());
        out.insert(out.end(), p, p + magic.size());
    }
    std::vector<std::byte> out;
};

class Reader {
public:
    explicit Reader(std::span<const std::byte> in) : in_(in) {}
    template <class T>
    bool get(T& value) {
        if (in_.size() - pos_ < sizeof(T)) return false;
        std::memcpy(&value, in_.data() + pos_, sizeof(T));
        pos_ += sizeof(T);
        return true;
    }
    template <class T>
    bool get_array(std::vector<T>& values, std::uint64_t count) {
        if ((in_.size() - pos_) / sizeof(T) < count) return false;
        values.resize(count);
        std::memcpy(values.data(), in_.data() + pos_, count * sizeof(T));
        pos_ += count * sizeof(T);
        return true;
    }
    bool magic(std::string_view expected) {
        if (in_.size() - pos_ < expected.size()) return false;
        bool same = std::memcmp(in_.data() + pos_, expected.data(), expected.size()) == 0;
        pos_ += expected.size();
        return same;
    }
    bool at_end() const { return pos_ == in_.size(); }

private:
    std::span<const std::byte> in_;
    std::size_t pos_ = 0;
};

}  // namespace

std::vector<std::byte> encode_snapshot(const DamageSnapshot& s) {
    Writer w;
    w.put_magic(kSnapshotMagic);
    w.put(static_cast<std::uint64_t>(s.damage.size()));
    w.put(static_cast<std::int64_t>(s.step));
    w.put(s.time_s);
    w.put(static_cast<std::int32_t>(s.stage_index));
    w.put(std::uint32_t{0});
    w.put_array(s.damage);
    std::vector<float> displacement = s.displacement;
    displacement.resize(3 * s.damage.size(), 0.0f);
    w.put_array(displacement);
    return std::move(w.out);
}

std::optional<DamageSnapshot> decode_snapshot(std::span<const std::byte> blob) {
    Reader r(blob);
    DamageSnapshot s;
    std::uint64_t n = 0;
    std::int64_t step = 0;
    std::int32_t stage = 0;
    std::uint32_t reserved = 0;
    if (!r.magic(kSnapshotMagic) || !r.get(n) || !r.get(step) || !r.get(s.time_s) ||
        !r.get(stage) || !r.get(reserved) || !r.get_array(s.damage, n) ||
        !r.get_array(s.displacement, 3 * n) || !r.at_end()) {
        return std::nullopt;
    }
    s.step = step;
    s.stage_index = stage;
    return s;
}

std::vector<std::byte> encode_body(const ParticleState& state) {
    Writer w;
    w.put_magic(kBodyMagic);
    std::size_t n = state.x.size();
    w.put(static_cast<std::uint64_t>(n));
    std::vector<double> xyz(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
        xyz[3 * i] = state.x[i];
        xyz[3 * i + 1] = i < state.y.size() ? state.y[i] : 0.0;
        xyz[3 * i + 2] = i < state.z.size() ? state.z[i] : 0.0;
    }
    w.put_array(xyz);
    return std::move(w.out);
}

std::optional<BodyPositions> decode_body(std::span<const std::byte> blob) {
    Reader r(blob);
    std::uint64_t n = 0;
    std::vector<double> xyz;
    if (!r.magic(kBodyMagic) || !r.get(n) || !r.get_array(xyz, 3 * n) || !r.at_end()) {
        return std::nullopt;
    }
    BodyPositions b;
    b.x.resize(n);
    b.y.resize(n);
    b.z.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        b.x[i] = xyz[3 * i];
        b.y[i] = xyz[3 * i + 1];
        b.z[i] = xyz[3 * i + 2];
    }
    return b;
}

}  // namespace peridyn::server
