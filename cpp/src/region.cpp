#include "neuroceril/region.hpp"

#include <algorithm>
#include <cmath>

namespace nc {

Vec Rng::pattern(int n, Activation act, double lambda, double pad) {
    Vec v(n);
    switch (act) {
        case Activation::Sign:
        case Activation::Tanh: {
            const float mag = act == Activation::Sign ? 1.0f : static_cast<float>(pad);
            for (int i = 0; i < n; i += 64) {
                const uint64_t r = next();
                for (int j = 0; j < 64 && i + j < n; ++j) v[i + j] = ((r >> j) & 1) ? mag : -mag;
            }
            break;
        }
        case Activation::Heaviside: {
            // Exactly round(lambda * n) ones (at least one), chosen by a partial shuffle:
            // a fixed count keeps the normalised learning rule's step size uniform.
            v.setZero();
            const int k = std::max(1, static_cast<int>(std::lround(lambda * n)));
            std::vector<int> idx(n);
            for (int i = 0; i < n; ++i) idx[i] = i;
            for (int i = 0; i < k; ++i) {
                const int j = i + static_cast<int>(next() % static_cast<uint64_t>(n - i));
                std::swap(idx[i], idx[j]);
                v[idx[i]] = 1.0f;
            }
            break;
        }
    }
    return v;
}

Vec hadamard_row(int n, int row) {
    Vec v(n);
    for (int j = 0; j < n; ++j) v[j] = (__builtin_popcount(static_cast<unsigned>(row & j)) & 1) ? -1.0f : 1.0f;
    return v;
}

Codebook::Codebook(int n, Activation act, CodeKind kind, double lambda, double pad)
    : n_(n), act_(act), kind_(kind), lambda_(lambda), pad_(pad), patterns_(n, 0), norms_(0) {}

int Codebook::index(const std::string& s) const {
    auto it = index_.find(s);
    if (it == index_.end()) throw UnknownName("symbol '" + s + "' is not in the code book");
    return it->second;
}

Eigen::Ref<const Vec> Codebook::pattern(int i) const {
    if (i < 0 || i >= size()) throw UnknownName("no symbol with index " + std::to_string(i));
    if (!names_only_) return patterns_.col(i);
    auto it = explicit_.find(i);
    if (it == explicit_.end())
        throw Error("symbol '" + symbols_[i] + "' has no pattern in a symbolic (emulated) network");
    return it->second;
}

int Codebook::add(const std::string& s, Rng& rng) {
    auto it = index_.find(s);
    if (it != index_.end()) return it->second;
    if (names_only_) {
        const int i = size();
        symbols_.push_back(s);
        index_.emplace(s, i);
        return i;
    }
    if (kind_ == CodeKind::Hadamard) {
        // Row 0 is all ones; skip it so that no symbol looks like a uniform bias.
        const int row = size() + 1;
        if (row >= n_) {
            throw ValueError("Hadamard code book of size " + std::to_string(n_) +
                             " cannot hold more than " + std::to_string(n_ - 1) + " symbols");
        }
        return add(s, hadamard_row(n_, row));
    }
    return add(s, rng.pattern(n_, act_, lambda_, pad_));
}

int Codebook::add(const std::string& s, const VecRef& pattern) {
    check_size(pattern.size(), n_, "pattern for symbol '" + s + "'");
    check_finite(pattern, "pattern for symbol '" + s + "'");
    auto it = index_.find(s);
    int i;
    if (names_only_) {
        if (it != index_.end()) {
            i = it->second;
        } else {
            i = size();
            symbols_.push_back(s);
            index_.emplace(s, i);
        }
        explicit_[i] = pattern;
        return i;
    }
    if (it != index_.end()) {
        i = it->second;
    } else {
        i = size();
        if (i == patterns_.cols()) {
            const Eigen::Index cap = std::max<Eigen::Index>(16, 2 * patterns_.cols());
            patterns_.conservativeResize(n_, cap);
            norms_.conservativeResize(cap);
        }
        symbols_.push_back(s);
        index_.emplace(s, i);
    }
    patterns_.col(i) = pattern;
    norms_[i] = pattern.norm();
    return i;
}

std::pair<int, float> Codebook::decode(const VecRef& x) const {
    const int s = size();
    if (s == 0 || names_only_) return {-1, 0.0f};
    check_size(x.size(), n_, "state to decode");
    const float xn = x.norm();
    if (xn == 0.0f) return {-1, 0.0f};
    Vec sims = patterns_.leftCols(s).transpose() * x;
    int best = 0;
    float best_sim = -2.0f;
    for (int i = 0; i < s; ++i) {
        const float c = norms_[i] > 0 ? sims[i] / (norms_[i] * xn) : 0.0f;
        if (c > best_sim) {
            best_sim = c;
            best = i;
        }
    }
    return {best, best_sim};
}

float Codebook::similarity(int i, const VecRef& x) const {
    check_size(x.size(), n_, "state to compare");
    const auto p = pattern(i);
    const float d = p.norm() * x.norm();
    return d > 0 ? p.dot(x) / d : 0.0f;
}

Region::Region(const RegionSpec& spec) : spec_(spec) {
    if (spec.size <= 0) throw ValueError("region '" + spec.name + "' must have at least one unit");
    if (spec.name.empty()) throw ValueError("a region needs a name");
    if (spec.activation == Activation::Heaviside && !(spec.lambda > 0 && spec.lambda <= 1))
        throw ValueError("region '" + spec.name + "': lambda must be in (0, 1]");
    if (spec.activation == Activation::Tanh && !(spec.pad > 0 && spec.pad < 1))
        throw ValueError("region '" + spec.name + "': pad must be in (0, 1)");
    if (spec.code == CodeKind::Hadamard) {
        if (spec.activation != Activation::Sign || (spec.size & (spec.size - 1)) != 0)
            throw ValueError("region '" + spec.name +
                             "': a Hadamard code book needs a sign region whose size is a power of two");
    }
    const int n = spec.size;
    input_ = Vec::Zero(n);
    stash_ = Vec::Zero(n);
    // A discrete region starts in a valid state of its activation (all -1, or all 0).
    output_ = Vec::Constant(n, spec.activation == Activation::Sign ? -1.0f : 0.0f);
    driven_.assign(n, 0);
    codebook_ = Codebook(n, spec.activation, spec.code, spec.lambda, spec.pad);
}

void Region::drive(const VecRef& x, const Vec* mask) {
    check_size(x.size(), size(), "input to region '" + name() + "'");
    any_driven_ = true;
    if (!mask) {
        input_ += x;
        all_driven_ = true;
        return;
    }
    for (int i = 0; i < size(); ++i) {
        if ((*mask)[i] != 0.0f) {
            input_[i] += x[i];
            driven_[i] = 1;
        }
    }
}

void Region::clamp(const VecRef& x) {
    check_size(x.size(), size(), "input to region '" + name() + "'");
    input_ = x;
    any_driven_ = all_driven_ = true;
}

void Region::set_output(const VecRef& x) {
    check_size(x.size(), size(), "output of region '" + name() + "'");
    check_finite(x, "output of region '" + name() + "'");
    for (int i = 0; i < size(); ++i) {
        const float v = x[i];
        const bool ok = spec_.activation == Activation::Sign        ? (v == 1.0f || v == -1.0f)
                        : spec_.activation == Activation::Heaviside ? (v == 0.0f || v == 1.0f)
                                                                    : (v >= -1.0f && v <= 1.0f);
        if (!ok) {
            throw ValueError("output of region '" + name() + "' has value " + std::to_string(v) +
                             " at unit " + std::to_string(i) + ", not allowed by its activation");
        }
    }
    output_ = x;
}

void Region::set_stash(const VecRef& x) {
    check_size(x.size(), size(), "stash of region '" + name() + "'");
    check_finite(x, "stash of region '" + name() + "'");
    stash_ = x;
}

void Region::activate_into(const VecRef& h, Vec& out) const {
    const int n = size();
    out.resize(n);
    switch (spec_.activation) {
        case Activation::Sign:
            for (int i = 0; i < n; ++i) out[i] = h[i] >= 0.0f ? 1.0f : -1.0f;
            break;
        case Activation::Heaviside: {
            const float th = static_cast<float>(spec_.threshold);
            for (int i = 0; i < n; ++i) out[i] = h[i] > th ? 1.0f : 0.0f;
            break;
        }
        case Activation::Tanh:
            out = h.array().tanh();
            break;
    }
}

Vec Region::target_preactivation(const VecRef& t) const {
    if (spec_.activation != Activation::Tanh) return t;
    const float p = static_cast<float>(spec_.pad);
    return t.array().max(-p).min(p).atanh();
}

bool Region::cycle() {
    if (!any_driven_ && spec_.gain > 0 && spec_.activation != Activation::Tanh) {
        // A discrete state under positive recurrent gain maps to itself.
        return false;
    }
    const float g = static_cast<float>(spec_.gain);
    if (!all_driven_) {
        for (int i = 0; i < size(); ++i)
            if (!driven_[i]) input_[i] = g * output_[i];
    }
    Vec next;
    activate_into(input_, next);
    const bool changed = next != output_;
    output_ = next;  // assign, never swap: Python may hold a view of this storage
    input_.setZero();
    if (any_driven_) std::fill(driven_.begin(), driven_.end(), 0);
    any_driven_ = all_driven_ = false;
    return changed;
}

}  // namespace nc
