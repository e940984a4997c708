#include "neuroceril/codebook.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_set>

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

Codebook::Codebook(std::shared_ptr<const Basis> basis, Activation act, CodeKind kind, double pad,
                   std::vector<int> order, std::string space)
    : n_(basis->size()), act_(act), kind_(kind), pad_(pad), space_(std::move(space)), basis_(std::move(basis)),
      order_(std::move(order)) {}

int Codebook::index(const std::string& s) const {
    auto it = index_.find(s);
    if (it == index_.end()) throw UnknownName("symbol '" + s + "' is not in the code book");
    return it->second;
}

int Codebook::add_name(const std::string& s) {
    const int i = size();
    symbols_.push_back(s);
    index_.emplace(s, i);
    return i;
}

int Codebook::free_patterns() const {
    if (!basis_) return -1;
    return static_cast<int>(order_.size() - next_slot_ + recycled_.size() - recycled_pos_);
}

void Codebook::mark_long_term() {
    fresh_since_mark_.clear();
    recycled_.clear();
    recycled_pos_ = 0;
    mark_runtime_ = next_runtime_;
}

void Codebook::forget_short_term() {
    std::vector<int> free = std::move(fresh_since_mark_);
    free.insert(free.end(), recycled_.begin() + static_cast<std::ptrdiff_t>(recycled_pos_), recycled_.end());
    recycled_ = std::move(free);
    recycled_pos_ = 0;
    fresh_since_mark_.clear();
    next_runtime_ = mark_runtime_;
}

int Codebook::take_slot() {
    if (recycled_pos_ < recycled_.size()) return recycled_[recycled_pos_++];
    if (next_slot_ >= order_.size()) {
        const bool masks = act_ == Activation::Heaviside;
        throw CapacityError("pattern space '" + space_ + "' is full: its " + std::to_string(n_) + " units (" +
                            std::to_string(basis_->blocks()) + " blocks of " + std::to_string(basis_->block()) +
                            ") hold " + std::to_string(order_.size()) + " orthogonal " +
                            (masks ? "block masks" : "patterns") + " and all are in use");
    }
    return order_[next_slot_++];
}

Spec Codebook::fresh_spec() {
    if (!basis_) throw Error("fresh_spec needs a spectral code book");
    const int slot = take_slot();
    fresh_since_mark_.push_back(slot);  // a memory made at run time, not a symbol's pattern
    return slot_spec(slot);
}

Spec Codebook::slot_spec(int slot) const {
    if (act_ == Activation::Heaviside) {
        Spec s;
        s.push(slot * basis_->block(), static_cast<float>(basis_->block()));
        return s;
    }
    Spec s = basis_->row(slot);
    if (act_ == Activation::Tanh) s = scaled(s, static_cast<float>(pad_));
    return s;
}

Vec Codebook::fresh(Rng& rng) {
    if (basis_) return basis_->synthesise(fresh_spec());
    if (kind_ == CodeKind::Hadamard) throw Error("a dense Hadamard code book has no fresh patterns");
    return rng.pattern(n_, act_, lambda_, pad_);
}

void Codebook::index_spec(int i) {
    const Spec& s = specs_[i];
    std::unordered_set<int> keys;
    const int shift = basis_->shift();
    for (int k : s.idx) keys.insert(act_ == Activation::Heaviside ? (k >> shift) : (k & (basis_->block() - 1)));
    for (int k : keys) by_row_[k].push_back(i);
}

int Codebook::add(const std::string& s, Rng& rng) {
    auto it = index_.find(s);
    if (it != index_.end()) return it->second;
    if (names_only_) return add_name(s);
    if (basis_) return add(s, slot_spec(take_slot()));
    if (kind_ == CodeKind::Hadamard) {
        // Row 0 is all ones; skip it so that no symbol looks like a uniform bias.
        const int row = size() + 1;
        if (row >= n_) {
            throw ValueError("Hadamard code book of size " + std::to_string(n_) + " cannot hold more than " +
                             std::to_string(n_ - 1) + " symbols");
        }
        return add(s, hadamard_row(n_, row));
    }
    return add(s, rng.pattern(n_, act_, lambda_, pad_));
}

int Codebook::add(const std::string& s, const Spec& pattern) {
    if (!basis_) throw Error("a spectral pattern for '" + s + "' in a dense code book");
    auto it = index_.find(s);
    int i;
    if (it != index_.end()) {
        i = it->second;
        // Replacing a pattern: drop the old index entries lazily (decode re-checks).
        specs_[i] = pattern;
        spec_norms_[i] = std::sqrt(basis_->norm2(pattern));
    } else {
        i = add_name(s);
        specs_.push_back(pattern);
        spec_norms_.push_back(std::sqrt(basis_->norm2(pattern)));
    }
    index_spec(i);
    return i;
}

int Codebook::add(const std::string& s, const VecRef& pattern) {
    check_size(pattern.size(), n_, [&] { return "pattern for symbol '" + s + "'"; });
    check_finite(pattern, "pattern for symbol '" + s + "'");
    if (basis_ && !names_only_) return add(s, basis_->analyse(pattern));
    auto it = index_.find(s);
    int i;
    if (names_only_) {
        i = it != index_.end() ? it->second : add_name(s);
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
        add_name(s);
    }
    patterns_.col(i) = pattern;
    norms_[i] = pattern.norm();
    return i;
}

const Spec& Codebook::spec(int i) const {
    if (!basis_) throw Error("code book of '" + space_ + "' is not spectral");
    if (i < 0 || i >= size() || i >= static_cast<int>(specs_.size()))
        throw UnknownName("no symbol with index " + std::to_string(i));
    return specs_[i];
}

Vec Codebook::pattern(int i) const {
    if (i < 0 || i >= size()) throw UnknownName("no symbol with index " + std::to_string(i));
    if (names_only_) {
        auto it = explicit_.find(i);
        if (it == explicit_.end())
            throw Error("symbol '" + symbols_[i] + "' has no pattern in a symbolic (emulated) network");
        return it->second;
    }
    if (basis_) return basis_->synthesise(specs_[i]);
    return patterns_.col(i);
}

std::pair<int, float> Codebook::decode(const Spec& x) const {
    if (!basis_ || names_only_ || size() == 0) return {-1, 0.0f};
    const double xn = std::sqrt(basis_->norm2(x));
    if (xn == 0.0) return {-1, 0.0f};
    std::vector<int>& seen = seen_;
    seen.clear();
    int best = -1;
    double best_sim = 0.0;
    const int shift = basis_->shift();
    int last_key = -1;
    for (int k : x.idx) {
        const int key = act_ == Activation::Heaviside ? (k >> shift) : (k & (basis_->block() - 1));
        if (key == last_key) continue;
        last_key = key;
        auto it = by_row_.find(key);
        if (it == by_row_.end()) continue;
        for (int i : it->second) {
            if (std::find(seen.begin(), seen.end(), i) != seen.end()) continue;
            seen.push_back(i);
            if (spec_norms_[i] == 0.0) continue;
            Traffic::add((specs_[i].nnz() + x.nnz()) * 8);
            const double c = basis_->dot(specs_[i], x) / (spec_norms_[i] * xn);
            if (c > best_sim) {
                best_sim = c;
                best = i;
            }
        }
    }
    return {best, static_cast<float>(best_sim)};
}

std::pair<int, float> Codebook::decode(const VecRef& x) const {
    const int s = size();
    if (s == 0 || names_only_) return {-1, 0.0f};
    check_size(x.size(), n_, "state to decode");
    if (basis_) return decode(basis_->analyse(x));
    const float xn = x.norm();
    if (xn == 0.0f) return {-1, 0.0f};
    Traffic::add(static_cast<std::size_t>(n_) * s * 4);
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

float Codebook::similarity(int i, const Spec& x) const {
    const Spec& p = spec(i);
    const double d = spec_norms_[i] * std::sqrt(basis_->norm2(x));
    return d > 0 ? static_cast<float>(basis_->dot(p, x) / d) : 0.0f;
}

float Codebook::similarity(int i, const VecRef& x) const {
    check_size(x.size(), n_, "state to compare");
    if (basis_ && !names_only_) return similarity(i, basis_->analyse(x));
    const Vec p = pattern(i);
    const float d = p.norm() * x.norm();
    return d > 0 ? p.dot(x) / d : 0.0f;
}

}  // namespace nc
