// Plain value types shared by the engine: vectors, errors and ternary bit patterns.
#pragma once

#include <Eigen/Dense>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace nc {

using Vec = Eigen::VectorXf;
using Mat = Eigen::MatrixXf;
using VecRef = Eigen::Ref<const Vec>;

// Every error the engine raises derives from Error, so the bindings can map the
// three families to KeyError / ValueError / RuntimeError without a catch-all that
// would hide bugs.
struct Error : std::runtime_error {
    using std::runtime_error::runtime_error;
};
// A region, connection, gate or symbol name that does not exist.
struct UnknownName : Error {
    using Error::Error;
};
// A vector or matrix whose shape does not match the region it is meant for.
struct ShapeError : Error {
    using Error::Error;
};
// A value the engine cannot accept (NaN, a non-bipolar state for a sign region, ...).
struct ValueError : Error {
    using Error::Error;
};
// The network's own check failed: a state that decodes to no symbol where one is
// needed, a converge with no fixed point, a pattern space with no free pattern. It
// names the timestep and the region, so a network too small for its program stops
// where it first goes wrong instead of computing on garbage.
struct SelfCheckError : Error {
    SelfCheckError(const std::string& what, long long t = -1, std::string region = "")
        : Error(what), timestep(t), region(std::move(region)) {}
    long long timestep;
    std::string region;
};

// A pattern whose entries are -1, 0 or +1, packed as two bit planes. Discrete
// regions only ever hold such patterns, and packing them turns the K dot products
// of a low-rank activation into popcounts: 64 units per instruction instead of one.
struct Bits {
    int n = 0;
    std::vector<uint64_t> nz;   // bit set where the entry is non-zero
    std::vector<uint64_t> neg;  // bit set where the entry is -1

    int words() const { return static_cast<int>(nz.size()); }
    bool operator==(const Bits& o) const { return n == o.n && nz == o.nz && neg == o.neg; }
};

// Packs x; throws ValueError if an entry is not -1, 0 or +1.
Bits pack(const VecRef& x);
// Packs x where every entry is known to be -1, 0 or +1 (no check).
void pack_unchecked(const VecRef& x, Bits& out);
// Is every entry of x exactly -1, 0 or +1?
bool is_ternary(const VecRef& x);
// sum_i a_i * b_i for two packed patterns of the same length.
int dot(const Bits& a, const Bits& b);
// Same, with a's planes given as raw word pointers (columns stored contiguously).
int dot(const uint64_t* a_nz, const uint64_t* a_neg, const Bits& b);
// The pattern a packed one stands for.
Vec unpack(const Bits& b);
// Number of non-zero entries.
int count_nonzero(const Bits& a);
// A 64-bit fingerprint of the sign pattern of x (its ternary image); equal patterns
// give equal hashes, so it names stored memories without keeping copies of them.
uint64_t hash_bits(const Bits& b);
uint64_t hash_pattern(const VecRef& x);

// Folds v into a running 64-bit hash (splitmix64 finaliser): cheap and well spread.
inline uint64_t hash_mix(uint64_t h, uint64_t v) {
    h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
    h ^= h >> 30;
    h *= 0xbf58476d1ce4e5b9ULL;
    h ^= h >> 27;
    h *= 0x94d049bb133111ebULL;
    h ^= h >> 31;
    return h;
}

// Bytes the engine's kernels read from their operands (weights, code books, states),
// counted where each kernel reads them: the benchmarks' measure of memory traffic per
// timestep (hardware counters are not available everywhere). Per thread.
struct Traffic {
    static uint64_t& bytes() {
        static thread_local uint64_t b = 0;
        return b;
    }
    static void add(std::size_t n) { bytes() += n; }
};

// Throws ValueError naming `what` if x holds a NaN or an infinity.
void check_finite(const VecRef& x, const std::string& what);
// Throws ShapeError naming `what` if size != n. `what` is a string or a callable that
// makes one, so that a message naming a region is composed only when the check fails:
// these checks run several times a timestep, and composing it was a heap string each.
[[noreturn]] void size_error(Eigen::Index size, Eigen::Index n, const std::string& what);
inline void check_size(Eigen::Index size, Eigen::Index n, const char* what) {
    if (size != n) size_error(size, n, what);
}
inline void check_size(Eigen::Index size, Eigen::Index n, const std::string& what) {
    if (size != n) size_error(size, n, what);
}
template <class What, class = std::enable_if_t<std::is_invocable_r_v<std::string, What>>>
inline void check_size(Eigen::Index size, Eigen::Index n, What&& what) {
    if (size != n) size_error(size, n, what());
}

}  // namespace nc
