#include "neuroceril/region.hpp"

#include <algorithm>
#include <cmath>

namespace nc {

namespace {

// Relative margin by which a block's leading coefficient must beat the rest before the
// activation is taken from it alone: float rounding in the dense route is far smaller,
// so both routes give the same units.
constexpr float kMargin = 1e-4f;

float tanh_of(float x, float) { return std::tanh(x); }

// A block of unit values for the dense route, allocated when a block first needs it
// (a region's scratch, kept between calls).
float* block_scratch(std::vector<float>& v, int block) {
    if (static_cast<int>(v.size()) < block) v.resize(block);
    return v.data();
}
float atanh_clip(float x, float pad) {
    const float c = std::max(-pad, std::min(pad, x));
    return std::atanh(c);
}

}  // namespace

Region::Region(const RegionSpec& spec, std::shared_ptr<Codebook> codebook)
    : spec_(spec), codebook_(std::move(codebook)) {
    if (spec.size <= 0) throw ValueError("region '" + spec.name + "' must have at least one unit");
    if (spec.name.empty()) throw ValueError("a region needs a name");
    if (spec.activation == Activation::Heaviside && !(spec.lambda > 0 && spec.lambda <= 1))
        throw ValueError("region '" + spec.name + "': lambda must be in (0, 1]");
    if (spec.activation == Activation::Tanh && !(spec.pad > 0 && spec.pad < 1))
        throw ValueError("region '" + spec.name + "': pad must be in (0, 1)");
    if (!codebook_) throw ValueError("region '" + spec.name + "' needs a code book");
    basis_ = codebook_->names_only() ? nullptr : codebook_->basis();
    const int n = spec.size;
    if (!basis_) {
        input_ = Vec::Zero(n);
        stash_ = Vec::Zero(n);
        // A discrete region starts in a valid state of its activation (all -1, or all 0).
        output_ = Vec::Constant(n, spec.activation == Activation::Sign ? -1.0f : 0.0f);
        driven_.assign(n, 0);
        return;
    }
    // A spectral region keeps nothing per unit until its units are asked for, so that a
    // namespace space of millions of units costs what it holds. It starts in a valid
    // state that is no symbol: row 0 of every block (codes never hand it out) for a sign
    // region, zero for a threshold or tanh region.
    in_acc_.resize(n);
    if (spec.activation == Activation::Sign) out_s_ = basis_->row(0);
    out_units_ok_ = false;
    stash_units_ok_ = false;
}

void Region::alloc_units() const {
    if (output_.size() == size()) return;
    // Allocated once: Python may hold views of this storage from now on.
    const int n = size();
    input_ = Vec::Zero(n);
    stash_ = Vec::Zero(n);
    output_ = Vec::Zero(n);
    driven_.assign(n, 0);
}

const Vec& Region::input() const {
    alloc_units();
    if (basis_ && !dense_in_) {
        // A read-only look at the pending coefficients (rare: tests and Python).
        SpecAccum& acc = const_cast<SpecAccum&>(in_acc_);
        Spec s = acc.take();
        acc.add(s, 1.0f);
        const Vec x = basis_->synthesise(s);
        input_ = x;  // copy into the existing storage: Python may hold a view
    }
    return input_;
}

const Vec& Region::output() const {
    alloc_units();
    if (basis_ && !out_units_ok_) {
        const Vec x = basis_->synthesise(out_s_);
        output_ = x;  // copy into the existing storage: Python may hold a view
        out_units_ok_ = true;
    }
    return output_;
}

const Vec& Region::stash() const {
    alloc_units();
    if (basis_ && !stash_units_ok_) {
        const Vec x = basis_->synthesise(stash_s_);
        stash_ = x;
        stash_units_ok_ = true;
    }
    return stash_;
}

const Spec& Region::output_spec() const {
    if (!basis_) throw Error("region '" + name() + "' is not spectral");
    if (!out_spec_ok_) {
        out_s_ = basis_->analyse(output_);
        out_spec_ok_ = true;
    }
    return out_s_;
}

const Spec& Region::stash_spec() const {
    if (!basis_) throw Error("region '" + name() + "' is not spectral");
    if (!stash_spec_ok_) {
        stash_s_ = basis_->analyse(stash_);
        stash_spec_ok_ = true;
    }
    return stash_s_;
}

void Region::to_dense_input() {
    if (dense_in_) return;
    alloc_units();
    Spec s = in_acc_.take();
    const Vec x = s.empty() ? Vec::Zero(size()) : basis_->synthesise(s);
    input_ = x;
    dense_in_ = true;
}

void Region::drive(const VecRef& x, const Vec* mask) {
    check_size(x.size(), size(), [&] { return "input to region '" + name() + "'"; });
    if (basis_) to_dense_input();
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

void Region::drive_spec(const Spec& s, float scale) {
    if (!basis_) {
        // A dense region driven from coefficients of a unit basis (B = 1). Added as a
        // whole vector, zeros too, so that a -0 input becomes +0 as in drive().
        Vec& x = units_in_;
        x.setZero(size());
        for (std::size_t k = 0; k < s.nnz(); ++k) x[s.idx[k]] = scale * s.val[k];
        drive(x);
        return;
    }
    any_driven_ = all_driven_ = true;
    if (dense_in_) {
        input_ += scale * basis_->synthesise(s);
        return;
    }
    in_acc_.add(s, scale);
}

void Region::clamp(const VecRef& x) {
    check_size(x.size(), size(), [&] { return "input to region '" + name() + "'"; });
    alloc_units();
    if (basis_) {
        in_acc_.clear();
        dense_in_ = true;
    }
    input_ = x;
    any_driven_ = all_driven_ = true;
}

void Region::clamp_spec(const Spec& s) {
    if (!basis_) throw Error("region '" + name() + "' is not spectral");
    in_acc_.clear();
    dense_in_ = false;
    in_acc_.add(s, 1.0f);
    any_driven_ = all_driven_ = true;
}

void Region::set_output(const VecRef& x) {
    check_size(x.size(), size(), [&] { return "output of region '" + name() + "'"; });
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
    assign_output(x);
}

void Region::assign_output(const VecRef& x) {
    alloc_units();
    output_ = x;  // assign, never swap: Python may hold a view of this storage
    out_units_ok_ = true;
    out_spec_ok_ = basis_ == nullptr;
    ++version_;
}

void Region::set_output_spec(const Spec& s) {
    if (!basis_) throw Error("region '" + name() + "' is not spectral");
    out_s_ = s;
    out_spec_ok_ = true;
    out_units_ok_ = false;
    ++version_;
}

void Region::set_stash(const VecRef& x) {
    check_size(x.size(), size(), [&] { return "stash of region '" + name() + "'"; });
    check_finite(x, "stash of region '" + name() + "'");
    alloc_units();
    stash_ = x;
    stash_units_ok_ = true;
    stash_spec_ok_ = basis_ == nullptr;
}

void Region::set_stash_spec(const Spec& s) {
    if (!basis_) throw Error("region '" + name() + "' is not spectral");
    stash_s_ = s;
    stash_spec_ok_ = true;
    stash_units_ok_ = false;
}

void Region::stash_output() {
    if (!basis_) {
        stash_ = output_;
        return;
    }
    if (out_spec_ok_) {
        set_stash_spec(out_s_);
    } else {
        set_stash(output_);
    }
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

void Region::map_odd_into(const Spec& h, float (*f)(float, float), float arg, Spec& out) const {
    const int B = basis_->block();
    out.clear();
    block_ranges(h, basis_->shift(), ranges_);
    for (const BlockRange& r : ranges_) {
        if (r.hi - r.lo == 1) {
            // One coefficient: the block's units are +-v/B, so f(+-v/B) = +-f(v/B).
            const float v = f(h.val[r.lo] / B, arg) * B;
            if (v != 0.0f) out.push(h.idx[r.lo], v);
            continue;
        }
        float* units = block_scratch(units_, B);
        basis_->synthesise_block(r.block, h, r.lo, r.hi, units);
        for (int j = 0; j < B; ++j) units[j] = f(units[j], arg);
        basis_->analyse_block(r.block, units, out);
    }
}

Spec Region::activate_spec(const Spec& h) const {
    Spec out;
    activate_spec_into(h, out);
    return out;
}

void Region::activate_spec_into(const Spec& h, Spec& out) const {
    Traffic::add(h.nnz() * 8);
    const int B = basis_->block();
    const int shift = basis_->shift();
    switch (spec_.activation) {
        case Activation::Tanh:
            map_odd_into(h, tanh_of, 0.0f, out);
            return;
        case Activation::Heaviside: {
            const float th = static_cast<float>(spec_.threshold);
            out.clear();
            block_ranges(h, shift, ranges_);
            for (const BlockRange& r : ranges_) {
                // Without sign flips a block's units are dc/B plus the other rows, whose
                // sum is bounded by their L1 norm over B: decide the block from dc if it can.
                float dc = 0.0f, rest = 0.0f;
                for (std::size_t k = r.lo; k < r.hi; ++k) {
                    if ((h.idx[k] & (B - 1)) == 0) dc = h.val[k];
                    else rest += std::fabs(h.val[k]);
                }
                if (!basis_->has_signs()) {
                    const float lo = (dc - rest) / B, hi = (dc + rest) / B;
                    const float slack = kMargin * (std::fabs(dc) + rest) / B + 1e-30f;
                    if (lo > th + slack) {
                        out.push(r.block * B, static_cast<float>(B));
                        continue;
                    }
                    if (hi < th - slack) continue;
                }
                float* units = block_scratch(units_, B);
                basis_->synthesise_block(r.block, h, r.lo, r.hi, units);
                bool any = false;
                for (int j = 0; j < B; ++j) {
                    units[j] = units[j] > th ? 1.0f : 0.0f;
                    any = any || units[j] != 0.0f;
                }
                if (any) basis_->analyse_block(r.block, units, out);
            }
            return;
        }
        case Activation::Sign: {
            out.clear();
            block_ranges(h, shift, ranges_);
            const std::vector<BlockRange>& ranges = ranges_;
            std::size_t next = 0;
            for (int b = 0; b < basis_->blocks(); ++b) {
                if (next == ranges.size() || ranges[next].block != b) {
                    // No input: every unit is sign(0) = +1.
                    basis_->ones_block(b, out);
                    continue;
                }
                const BlockRange& r = ranges[next++];
                std::size_t lead = r.lo;
                float total = 0.0f;
                for (std::size_t k = r.lo; k < r.hi; ++k) {
                    total += std::fabs(h.val[k]);
                    if (std::fabs(h.val[k]) > std::fabs(h.val[lead])) lead = k;
                }
                const float top = std::fabs(h.val[lead]);
                if (top - (total - top) > kMargin * total) {
                    // The leading row outweighs all others on every unit.
                    out.push(h.idx[lead], h.val[lead] > 0 ? static_cast<float>(B) : -static_cast<float>(B));
                    continue;
                }
                float* units = block_scratch(units_, B);
                basis_->synthesise_block(r.block, h, r.lo, r.hi, units);
                for (int j = 0; j < B; ++j) units[j] = units[j] >= 0.0f ? 1.0f : -1.0f;
                basis_->analyse_block(r.block, units, out);
            }
            return;
        }
    }
}

Vec Region::target_preactivation(const VecRef& t) const {
    if (spec_.activation != Activation::Tanh) return t;
    const float p = static_cast<float>(spec_.pad);
    return t.array().max(-p).min(p).atanh();
}

Spec Region::target_preactivation(const Spec& t) const {
    Spec out;
    target_preactivation_into(t, out);
    return out;
}

void Region::target_preactivation_into(const Spec& t, Spec& out) const {
    if (spec_.activation != Activation::Tanh) out = t;
    else map_odd_into(t, atanh_clip, static_cast<float>(spec_.pad), out);
}

bool Region::cycle() {
    return basis_ ? cycle_spectral() : cycle_dense();
}

bool Region::cycle_dense() {
    if (!any_driven_ && spec_.gain > 0 && spec_.activation != Activation::Tanh) {
        // A discrete state under positive recurrent gain maps to itself.
        return false;
    }
    Traffic::add(static_cast<std::size_t>(size()) * 12);  // input, output, next
    const float g = static_cast<float>(spec_.gain);
    const Vec& out = output();
    if (!all_driven_) {
        for (int i = 0; i < size(); ++i)
            if (!driven_[i]) input_[i] = g * out[i];
    }
    Vec& next = next_units_;
    activate_into(input_, next);
    const bool changed = next != out;
    if (changed || basis_) assign_output(next);
    input_.setZero();
    if (any_driven_) std::fill(driven_.begin(), driven_.end(), 0);
    any_driven_ = all_driven_ = false;
    dense_in_ = false;
    return changed;
}

bool Region::cycle_spectral() {
    if (dense_in_) return cycle_dense();
    if (!any_driven_) {
        if (spec_.gain > 0 && spec_.activation != Activation::Tanh) return false;
        scaled_into(output_spec(), static_cast<float>(spec_.gain), in_buf_);
        activate_spec_into(in_buf_, next_s_);
        const bool changed = next_s_ != out_s_;
        if (changed) adopt_output_spec();
        return changed;
    }
    // Reused storage: the input, the next state and the old state trade buffers, so a
    // cycle allocates nothing once they have grown.
    in_acc_.take_into(in_buf_);
    activate_spec_into(in_buf_, next_s_);
    any_driven_ = all_driven_ = false;
    const bool changed = !out_spec_ok_ || next_s_ != out_s_;
    if (changed) adopt_output_spec();
    return changed;
}

void Region::adopt_output_spec() {
    std::swap(out_s_, next_s_);
    out_spec_ok_ = true;
    out_units_ok_ = false;
    ++version_;
}

}  // namespace nc
