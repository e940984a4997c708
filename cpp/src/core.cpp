#include "neuroceril/core.hpp"

#include <cmath>

namespace nc {


void pack_unchecked(const VecRef& x, Bits& out) {
    const int n = static_cast<int>(x.size());
    const int w = (n + 63) / 64;
    out.n = n;
    out.nz.assign(w, 0);
    out.neg.assign(w, 0);
    const float* p = x.data();
    for (int i = 0; i < n; ++i) {
        const uint64_t bit = 1ULL << (i & 63);
        if (p[i] != 0.0f) out.nz[i >> 6] |= bit;
        if (p[i] < 0.0f) out.neg[i >> 6] |= bit;
    }
}

bool is_ternary(const VecRef& x) {
    for (Eigen::Index i = 0; i < x.size(); ++i) {
        const float v = x[i];
        if (v != 0.0f && v != 1.0f && v != -1.0f) return false;
    }
    return true;
}

Bits pack(const VecRef& x) {
    if (!is_ternary(x)) throw ValueError("pattern has entries other than -1, 0 and +1");
    Bits b;
    pack_unchecked(x, b);
    return b;
}

int dot(const uint64_t* a_nz, const uint64_t* a_neg, const Bits& b) {
    int both = 0, differ = 0;
    const int w = b.words();
    for (int i = 0; i < w; ++i) {
        const uint64_t m = a_nz[i] & b.nz[i];
        both += __builtin_popcountll(m);
        differ += __builtin_popcountll(m & (a_neg[i] ^ b.neg[i]));
    }
    return both - 2 * differ;
}

int dot(const Bits& a, const Bits& b) { return dot(a.nz.data(), a.neg.data(), b); }

Vec unpack(const Bits& b) {
    Vec x = Vec::Zero(b.n);
    for (int i = 0; i < b.n; ++i) {
        const uint64_t bit = 1ULL << (i & 63);
        if (b.nz[i >> 6] & bit) x[i] = (b.neg[i >> 6] & bit) ? -1.0f : 1.0f;
    }
    return x;
}

int count_nonzero(const Bits& a) {
    int c = 0;
    for (uint64_t w : a.nz) c += __builtin_popcountll(w);
    return c;
}

uint64_t hash_bits(const Bits& b) {
    uint64_t h = static_cast<uint64_t>(b.n);
    for (int i = 0; i < b.words(); ++i) h = hash_mix(hash_mix(h, b.nz[i]), b.neg[i]);
    return h;
}

uint64_t hash_pattern(const VecRef& x) {
    // Hash the ternary image (sign and support) so that a real-valued state and the
    // discrete memory it represents share a name.
    Bits b;
    const int n = static_cast<int>(x.size());
    b.n = n;
    b.nz.assign((n + 63) / 64, 0);
    b.neg.assign((n + 63) / 64, 0);
    for (int i = 0; i < n; ++i) {
        const uint64_t bit = 1ULL << (i & 63);
        if (x[i] != 0.0f) b.nz[i >> 6] |= bit;
        if (x[i] < 0.0f) b.neg[i >> 6] |= bit;
    }
    return hash_bits(b);
}

void check_finite(const VecRef& x, const std::string& what) {
    if (!x.allFinite()) throw ValueError(what + " contains NaN or infinite values");
}

void size_error(Eigen::Index size, Eigen::Index n, const std::string& what) {
    throw ShapeError(what + " has size " + std::to_string(size) + ", expected " + std::to_string(n));
}

}  // namespace nc
