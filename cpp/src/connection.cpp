#include "neuroceril/connection.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>

#include <algorithm>
#include <map>
#include <cmath>
#include <optional>
#include <unordered_set>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace nc {

namespace {

bool all_discrete(const std::vector<Region*>& rs) {
    for (const Region* r : rs)
        if (!r->discrete()) return false;
    return true;
}

bool all_spectral(const std::vector<Region*>& rs) {
    for (const Region* r : rs)
        if (!r->spectral()) return false;
    return true;
}

// A dense vector as coefficients of the unit basis (B = 1).
Spec unit_spec(const VecRef& x) {
    Spec s;
    for (Eigen::Index i = 0; i < x.size(); ++i)
        if (x[i] != 0.0f) s.push(static_cast<int>(i), x[i]);
    return s;
}

Vec units_of(const Spec& s, int n) {
    Vec x = Vec::Zero(n);
    for (std::size_t k = 0; k < s.nnz(); ++k) x[s.idx[k]] = s.val[k];
    return x;
}

// The dynamics are deterministic: once a state recurs, the rest of a converge's budget
// only goes round the cycle, so the state after max_iters iterations is read off it.
template <class State>
class CycleSkip {
public:
    void remember(const State& x, uint64_t hash, int it) {
        at_[hash].push_back(it);
        seen_.push_back(x);
    }
    // x is the state after `it` iterations. If it occurred before, x becomes the state
    // after max_iters, the skipped iterations are counted, it = max_iters and the result
    // is true; otherwise x is remembered.
    bool skip(State& x, uint64_t hash, int& it, int max_iters, long long& activations) {
        auto& same = at_[hash];
        for (int k : same) {
            if (seen_[k] == x) {
                x = seen_[k + (max_iters - it) % (it - k)];
                activations += max_iters - it;
                it = max_iters;
                return true;
            }
        }
        same.push_back(it);
        seen_.push_back(x);
        return false;
    }

private:
    std::vector<State> seen_;
    std::unordered_map<uint64_t, std::vector<int>> at_;
};

}  // namespace

Connection::Connection(const ConnectionSpec& spec, std::vector<Region*> sources, Region* target)
    : spec_(spec), sources_(std::move(sources)), target_(target) {
    const std::string where = "connection '" + spec.name + "'";
    if (sources_.empty()) throw ValueError(where + " needs at least one source region");
    for (const Region* r : sources_) source_size_ += r->size();
    if (spec.kind == ConnKind::Auto && (sources_.size() != 1 || sources_[0] != target_))
        throw ValueError(where + ": an auto-associative connection maps a region onto itself");
    if (!(spec.decay >= 0.0 && spec.decay < 1.0)) throw ValueError(where + ": decay must be in [0, 1)");
    if (spec.kind == ConnKind::Compare) {
        if (sources_.size() == 2 && sources_[0]->size() != sources_[1]->size())
            throw ShapeError(where + ": the two regions a compare connection matches must have one size");
        if (sources_.size() > 2) throw ValueError(where + ": a compare connection has one or two sources");
        spectral_path_ = all_spectral(sources_) && target_->spectral() &&
                         (sources_.size() == 1 || sources_[0]->basis() == sources_[1]->basis());
        return;
    }
    if (spec.kind == ConnKind::Copy) {
        if (sources_.size() != 1 || sources_[0]->size() != target_->size())
            throw ShapeError(where + ": a copy connection joins one source to a target of the same size");
        spectral_path_ = sources_[0]->spectral() && target_->basis() == sources_[0]->basis();
        return;
    }
    Representation rep = spec.representation;
    const bool spectral_ok = all_spectral(sources_);
    if (rep == Representation::Spectral && !spectral_ok)
        throw ValueError(where + ": spectral weights need sources with Hadamard or orthogonal codes");
    if (spectral_ok && (rep == Representation::Auto || rep == Representation::Spectral)) {
        SourceLayout layout;
        for (const Region* r : sources_) {
            layout.parts.push_back({layout.size, r->size(), r->basis()->block()});
            layout.size += r->size();
        }
        const Basis* tb = target_->basis();
        sweights_.emplace(std::move(layout), target_->size(), tb ? tb->block() : 1, tb ? tb->shift() : 0,
                          spec.kind == ConnKind::Auto);
        spectral_path_ = true;
        return;
    }
    if (!all_discrete(sources_)) {
        // Packed low-rank terms need ternary source patterns.
        if (rep == Representation::LowRank)
            throw ValueError(where + ": low-rank weights need discrete (sign or heaviside) sources");
        rep = Representation::Dense;
    }
    if (rep == Representation::Spectral) rep = Representation::Auto;
    weights_.emplace(target_->size(), source_size_, rep, spec.kind == ConnKind::Auto);
}

const Weights& Connection::weights() const {
    if (!weights_) throw ValueError("connection '" + name() + "' has no dense or low-rank weights");
    return *weights_;
}

Weights& Connection::weights() {
    if (!weights_) throw ValueError("connection '" + name() + "' has no dense or low-rank weights");
    return *weights_;
}

const SpectralWeights& Connection::spectral_weights() const {
    if (!sweights_) throw ValueError("connection '" + name() + "' has no spectral weights");
    return *sweights_;
}

int Connection::rank() const {
    if (sweights_) return sweights_->rank();
    if (weights_) return weights_->rank();
    return spec_.kind == ConnKind::Compare ? 1 : 0;
}

std::size_t Connection::bytes() const {
    if (sweights_) return sweights_->bytes();
    if (weights_) return weights_->bytes();
    return spec_.kind == ConnKind::Compare ? static_cast<std::size_t>(source_size_) * sizeof(float) : 0;
}

Mat Connection::weight_matrix() const {
    if (weights_) return weights_->to_dense();
    if (!sweights_) throw ValueError("connection '" + name() + "' has no learned weight matrix");
    Mat W = Mat::Zero(target_->size(), source_size_);
    for (const auto& [x, u] : sweights_->terms()) {
        Vec xv(source_size_);
        Eigen::Index off = 0;
        for (const Region* r : sources_) {
            Spec part;
            for (std::size_t k = 0; k < x.nnz(); ++k)
                if (x.idx[k] >= off && x.idx[k] < off + r->size()) part.push(x.idx[k] - static_cast<int>(off), x.val[k]);
            xv.segment(off, r->size()) = r->basis()->synthesise(part);
            off += r->size();
        }
        const Vec uv = target_->spectral() ? target_->basis()->synthesise(u) : units_of(u, target_->size());
        W += uv * xv.transpose();
    }
    if (spec_.kind == ConnKind::Auto) W.diagonal().setZero();
    return W;
}

// -- dense and low-rank route ----------------------------------------------------------

Vec Connection::source_state(const Mask* src_mask, bool from_stash) const {
    Traffic::add(static_cast<std::size_t>(source_size_) * (src_mask ? 8 : 4));
    Vec x(source_size_);
    Eigen::Index off = 0;
    for (const Region* r : sources_) {
        x.segment(off, r->size()) = from_stash ? r->stash() : r->output();
        off += r->size();
    }
    if (src_mask) {
        const Vec& m = src_mask->units();
        if (spec_.kind == ConnKind::Compare && sources_.size() == 2 && src_mask->n == sources_[0]->size()) {
            // A match detector gated by a context compares the two regions on its units.
            const Eigen::Index n = src_mask->n;
            x.head(n).array() *= m.array();
            x.tail(n).array() *= m.array();
            return x;
        }
        check_size(src_mask->n, source_size_, [&] { return "source context mask of '" + name() + "'"; });
        x.array() *= m.array();
    }
    return x;
}

Vec Connection::compute(const Mask* src_mask, const Mask* tgt_mask, bool from_stash) const {
    Vec y;
    if (spectral_path_) {
        const Spec s = compute_spec(src_mask, from_stash);
        y = target_->spectral() ? target_->basis()->synthesise(s) : units_of(s, target_->size());
    } else {
        const Vec x = source_state(src_mask, from_stash);
        y = Vec::Zero(target_->size());
        if (spec_.kind == ConnKind::Copy) {
            y = target_->target_preactivation(x);
        } else if (spec_.kind == ConnKind::Compare) {
            const Codebook& cb = target_->codebook();
            const Vec a = cb.pattern(spec_.true_symbol);
            const Vec b = cb.pattern(spec_.false_symbol);
            float s;
            if (sources_.size() == 2) {
                const Eigen::Index n = sources_[0]->size();
                const float norm2 = x.head(n).squaredNorm();
                s = norm2 > 0 ? x.head(n).dot(x.tail(n)) / norm2 : 0.0f;
            } else {
                s = stored_norm2_ > 0 ? stored_.dot(x) / stored_norm2_ : 0.0f;
            }
            last_similarity_ = s;
            // Similarity 1 gives the true pattern, 0 the false one; the sign splits at 1/2.
            y = target_->target_preactivation(b) +
                s * (target_->target_preactivation(a) - target_->target_preactivation(b));
        } else if (weights_->is_dense()) {
            apply_units(x, nullptr, y);
        } else {
            if (!is_ternary(x))
                throw ValueError("connection '" + name() + "': source state is not a discrete pattern");
            Bits xb;
            pack_unchecked(x, xb);
            apply_units(x, &xb, y);
        }
    }
    if (tgt_mask) {
        check_size(tgt_mask->n, target_->size(), [&] { return "target context mask of '" + name() + "'"; });
        y.array() *= tgt_mask->units().array();
    }
    return y;
}

void Connection::activate(const Mask* src_mask, const Mask* tgt_mask) {
    if (spectral_path_ && !tgt_mask) {
        // Into reused buffers: every timestep runs several of these.
        compute_spec_into(src_mask, false, out_buf_);
        target_->drive_spec(out_buf_);
    } else {
        const Vec y = compute(src_mask, tgt_mask);
        target_->drive(y, tgt_mask ? &tgt_mask->units() : nullptr);
    }
    ++stats_.activations;
}

std::pair<int, bool> Connection::note_pattern(const VecRef& x) { return note_key(hash_pattern(x)); }

int Connection::pattern_id(const VecRef& x) const {
    if (x.size() != source_size_) return -1;
    if (spectral_path_ && sources_.size() == 1) return pattern_id(sources_[0]->basis()->analyse(x));
    const int* id = ids_.find(hash_pattern(x));
    return id ? *id : -1;
}

int Connection::pattern_id(const Spec& x) const {
    // No learned pattern has this many coefficients: no need to hash it.
    if (!learned_nnz_.count(x.nnz())) return -1;
    const int* id = ids_.find(hash_spec(x));
    return id ? *id : -1;
}

int Connection::target_pattern_id() const {
    if (spectral_path_) return pattern_id(target_->output_spec());
    return pattern_id(target_->output());
}

std::pair<int, bool> Connection::learn(const Mask* src_mask, const Mask* tgt_mask, bool src_stash,
                                       bool tgt_stash) {
    if (spectral_path_) return learn_spectral(src_mask, tgt_mask, src_stash, tgt_stash);
    const Vec x = source_state(src_mask, src_stash);
    const float denom = x.squaredNorm();
    if (denom == 0.0f)
        throw ValueError("connection '" + name() + "': cannot learn from an all-zero source pattern");
    if (spec_.kind == ConnKind::Copy || (spec_.kind == ConnKind::Compare && sources_.size() == 2))
        throw ValueError("connection '" + name() + "' is fixed and does not learn");
    ++stats_.learnings;
    if (spec_.kind == ConnKind::Compare) {
        stored_ = x;
        stored_norm2_ = denom;
        return note_pattern(x);
    }
    if (spec_.decay > 0) weights_->scale(static_cast<float>(1.0 - spec_.decay));
    const Vec t = target_->target_preactivation(tgt_stash ? target_->stash() : target_->output());
    Vec u;
    if (spec_.rule == Rule::StoreErase) {
        u = (t - compute(src_mask, nullptr, src_stash)) / denom;
    } else {
        u = (static_cast<float>(spec_.rate) / denom) * t;
    }
    if (tgt_mask) {
        check_size(tgt_mask->n, target_->size(), [&] { return "target context mask of '" + name() + "'"; });
        u.array() *= tgt_mask->units().array();
    }
    Bits xb;
    const bool packed = !weights_->is_dense() || lt_ || is_ternary(x);
    if (packed) pack_unchecked(x, xb);
    if (lt_) {
        if (!is_ternary(x))
            throw ValueError("connection '" + name() + "': short-term learning needs a discrete source pattern");
        short_term_update(u * denom, tgt_mask, x, xb, denom);  // u * denom: the residual r
    } else {
        weights_->add_outer(u, tgt_mask, x, weights_->is_dense() ? nullptr : &xb);
        if (packed) record_key(xb);
    }
    return note_pattern(x);
}

void Connection::flash(const Mat& X, const Mat& Y) {
    const std::string where = "flash into '" + name() + "'";
    check_size(X.rows(), source_size_, where + ": source patterns (rows)");
    check_size(Y.rows(), target_->size(), where + ": target patterns (rows)");
    check_size(Y.cols(), X.cols(), where + ": number of target patterns");
    if (!X.allFinite() || !Y.allFinite()) throw ValueError(where + ": patterns contain NaN or infinity");
    if (spec_.kind == ConnKind::Compare || spec_.kind == ConnKind::Copy)
        throw ValueError(where + ": only hetero and auto connections learn in batches");
    if (lt_) throw ValueError(where + ": long-term memory is frozen (flash builds it before freeze_long_term)");
    if (X.cols() == 0) return;
    if (spectral_path_) {
        std::vector<Spec> xs(X.cols()), ys(X.cols());
        for (Eigen::Index p = 0; p < X.cols(); ++p) {
            Eigen::Index off = 0;
            for (const Region* r : sources_) {
                const Spec part = r->basis()->analyse(X.col(p).segment(off, r->size()));
                for (std::size_t k = 0; k < part.nnz(); ++k) xs[p].push(part.idx[k] + static_cast<int>(off), part.val[k]);
                off += r->size();
            }
            ys[p] = target_->spectral() ? target_->basis()->analyse(Y.col(p)) : unit_spec(Y.col(p));
        }
        flash_spec(xs, ys);
        return;
    }
    const bool packed = !weights_->is_dense() || all_discrete(sources_);
    // A repeated source keeps its last target, as sequential store-erase would.
    std::vector<Eigen::Index> keep;
    {
        std::unordered_map<uint64_t, Eigen::Index> last;
        for (Eigen::Index p = 0; p < X.cols(); ++p) {
            if (packed && !is_ternary(X.col(p)))
                throw ValueError(where + ": source pattern " + std::to_string(p) + " is not discrete");
            if (X.col(p).squaredNorm() == 0.0f)
                throw ValueError(where + ": source pattern " + std::to_string(p) + " is all zero");
            last[hash_pattern(X.col(p))] = p;
        }
        for (Eigen::Index p = 0; p < X.cols(); ++p)
            if (last[hash_pattern(X.col(p))] == p) keep.push_back(p);
    }
    const Eigen::Index P = static_cast<Eigen::Index>(keep.size());
    Mat Xk(source_size_, P), T(target_->size(), P);
    for (Eigen::Index i = 0; i < P; ++i) {
        Xk.col(i) = X.col(keep[i]);
        T.col(i) = target_->target_preactivation(Y.col(keep[i]));
    }
    if (spec_.decay > 0) weights_->scale(static_cast<float>(std::pow(1.0 - spec_.decay, double(P))));
    Mat U(target_->size(), P);
    if (spec_.rule == Rule::Hebbian) {
        for (Eigen::Index i = 0; i < P; ++i)
            U.col(i) = (static_cast<float>(spec_.rate) / Xk.col(i).squaredNorm()) * T.col(i);
    } else {
        // Residuals of what is already stored, then W += R (X^T X)^-1 X^T.
        Mat R = T;
        Bits xb;
        for (Eigen::Index i = 0; i < P; ++i) {
            Vec y = Vec::Zero(target_->size());
            if (weights_->is_dense()) {
                weights_->apply(Xk.col(i), nullptr, y);
            } else {
                pack_unchecked(Xk.col(i), xb);
                weights_->apply(Xk.col(i), &xb, y);
            }
            R.col(i) -= y;
        }
        Eigen::MatrixXd G(P, P);
        if (packed) {
            std::vector<Bits> bits(P);
            for (Eigen::Index i = 0; i < P; ++i) pack_unchecked(Xk.col(i), bits[i]);
#pragma omp parallel for schedule(dynamic, 16)
            for (Eigen::Index i = 0; i < P; ++i)
                for (Eigen::Index j = 0; j <= i; ++j) G(i, j) = G(j, i) = dot(bits[i], bits[j]);
        } else {
            G = (Xk.transpose() * Xk).cast<double>();
        }
        Eigen::LDLT<Eigen::MatrixXd> ldlt(G);
        Eigen::MatrixXd Rt = R.transpose().cast<double>();
        R.resize(0, 0);
        // The solve G S = R^T has one right-hand side per target unit and costs
        // O(units x P^2): at 40000 units and P = 4000 it was ~90% of flash's time, on one
        // core, because Eigen's triangular solves are single-threaded. The right-hand
        // sides are independent, so solve column blocks of R^T on separate threads, in
        // place (which also saves a second P x units double matrix). Each column sees the
        // same factorisation; only Eigen's internal blocking may differ (rounding level).
        const bool positive = ldlt.info() == Eigen::Success && ldlt.isPositive();
        std::optional<Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>> cod;
        if (!positive) cod.emplace(G);
        const Eigen::Index ncols = Rt.cols();
        const double work = static_cast<double>(P) * static_cast<double>(P) * static_cast<double>(ncols);
#ifdef _OPENMP
        const int threads = work >= double(1 << 22) ? std::max(1, omp_get_max_threads()) : 1;
#else
        const int threads = 1;
#endif
        (void)work;
#pragma omp parallel for num_threads(threads) schedule(static)
        for (int t = 0; t < threads; ++t) {
            const Eigen::Index c0 = ncols * t / threads, c1 = ncols * (t + 1) / threads;
            if (c1 == c0) continue;
            auto blk = Rt.middleCols(c0, c1 - c0);
            if (positive) {
                ldlt.solveInPlace(blk);
            } else {
                blk = cod->solve(Eigen::MatrixXd(blk));
            }
        }
        U = Rt.transpose().cast<float>();
    }
    weights_->add_batch(U, Xk);
    for (Eigen::Index i = 0; i < P; ++i) note_pattern(Xk.col(i));
    if (packed) {
        Bits xb;
        for (Eigen::Index i = 0; i < P; ++i) {
            pack_unchecked(Xk.col(i), xb);
            record_key(xb);
        }
    }
    stats_.learnings += P;
}

int Connection::converge(int max_iters) {
    if (spec_.kind != ConnKind::Auto) throw ValueError("converge needs an auto-associative connection, not '" + name() + "'");
    if (spectral_path_) return converge_spectral(max_iters);
    Vec x = target_->output();
    Vec h(x.size()), next;
    Bits xb;
    int it = 0;
    converged_ = false;
    CycleSkip<Vec> cycle;
    cycle.remember(x, hash_pattern(x), 0);
    while (it < max_iters) {
        h.setZero();
        if (weights_->is_dense()) {
            apply_units(x, nullptr, h);
        } else {
            pack_unchecked(x, xb);
            apply_units(x, &xb, h);
        }
        target_->activate_into(h, next);
        ++it;
        ++stats_.activations;
        if (next == x) {
            converged_ = true;
            break;
        }
        x.swap(next);
        if (cycle.skip(x, hash_pattern(x), it, max_iters, stats_.activations)) break;
    }
    target_->assign_output(x);
    return it;
}

// -- spectral route ----------------------------------------------------------------------

Mask mask_of_spec(const Region& r, const Spec& s) {
    const Basis& b = *r.basis();
    std::vector<char> on(b.blocks(), 0);
    bool blocks = !b.has_signs();
    for (std::size_t k = 0; k < s.nnz() && blocks; ++k) {
        blocks = (s.idx[k] & (b.block() - 1)) == 0 && s.val[k] == static_cast<float>(b.block());
        if (blocks) on[s.idx[k] >> b.shift()] = 1;
    }
    if (blocks) return Mask::from_blocks(r.size(), b.block(), std::move(on));
    return Mask::from_state(b.synthesise(s));
}

Spec mask_coefficients(const Spec& x, const Basis& b, const Mask& m) {
    Spec out;
    mask_coefficients_into(x, b, m, out);
    return out;
}

void mask_coefficients_into(const Spec& x, const Basis& b, const Mask& m, Spec& out) {
    if (m.block == b.block() && static_cast<int>(m.on.size()) == b.blocks()) {
        out.clear();
        for (std::size_t k = 0; k < x.nnz(); ++k)
            if (m.on[x.idx[k] >> b.shift()]) out.push(x.idx[k], x.val[k]);
        return;
    }
    check_size(m.n, b.size(), "context mask");
    Vec units = b.synthesise(x);
    units.array() *= m.units().array();
    out = b.analyse(units);
}

Spec Connection::mask_spec(const Spec& x, const Region& src, const Mask& m) const {
    Spec out;
    mask_spec_into(x, src, m, out);
    return out;
}

void Connection::mask_spec_into(const Spec& x, const Region& src, const Mask& m, Spec& out) const {
    check_size(m.n, src.size(), [&] { return "source context mask of '" + name() + "'"; });
    mask_coefficients_into(x, *src.basis(), m, out);
}

Spec Connection::source_spec(const Mask* src_mask, bool from_stash) const {
    Spec buf;
    const Spec& x = source_spec_ref(src_mask, from_stash, buf);
    if (&x == &buf) return buf;  // moved out (a local returned by name)
    return x;
}

const Spec& Connection::source_spec_ref(const Mask* src_mask, bool from_stash, Spec& buf) const {
    if (!spectral_path_) throw Error("connection '" + name() + "' does not run on coefficients");
    auto state = [&](const Region* r) -> const Spec& { return from_stash ? r->stash_spec() : r->output_spec(); };
    if (sources_.size() == 1) {
        if (!src_mask) return state(sources_[0]);
        mask_spec_into(state(sources_[0]), *sources_[0], *src_mask, buf);
        return buf;
    }
    const bool paired = spec_.kind == ConnKind::Compare && src_mask && src_mask->n == sources_[0]->size();
    if (src_mask && !paired) {
        // A mask over several sources: apply it in unit space (not used by the machine).
        check_size(src_mask->n, source_size_, [&] { return "source context mask of '" + name() + "'"; });
        Vec x = source_state(src_mask, from_stash);
        buf.clear();
        Eigen::Index off = 0;
        for (const Region* r : sources_) {
            const Spec part = r->basis()->analyse(x.segment(off, r->size()));
            for (std::size_t k = 0; k < part.nnz(); ++k) buf.push(part.idx[k] + static_cast<int>(off), part.val[k]);
            off += r->size();
        }
        return buf;
    }
    buf.clear();
    int off = 0;
    for (const Region* r : sources_) {
        const Spec part = paired ? mask_spec(state(r), *r, *src_mask) : state(r);
        for (std::size_t k = 0; k < part.nnz(); ++k) buf.push(part.idx[k] + off, part.val[k]);
        off += r->size();
    }
    return buf;
}

Spec Connection::target_spec(const Region& r, bool from_stash) const {
    if (r.spectral()) return from_stash ? r.stash_spec() : r.output_spec();
    return unit_spec(from_stash ? r.stash() : r.output());
}

Spec Connection::spectral_compare(const Mask* src_mask, bool from_stash) const {
    double s = 0.0;
    if (sources_.size() == 2) {
        auto state = [&](const Region* r) -> Spec {
            const Spec& x = from_stash ? r->stash_spec() : r->output_spec();
            return src_mask ? mask_spec(x, *r, *src_mask) : x;
        };
        const Spec a = state(sources_[0]), b = state(sources_[1]);
        const Basis& basis = *sources_[0]->basis();
        const double norm2 = basis.norm2(a);
        s = norm2 > 0 ? basis.dot(a, b) / norm2 : 0.0;
    } else {
        const Spec x = source_spec(src_mask, from_stash);
        s = stored_norm2_ > 0 ? sources_[0]->basis()->dot(stored_spec_, x) / stored_norm2_ : 0.0;
    }
    last_similarity_ = static_cast<float>(s);
    const Codebook& cb = target_->codebook();
    const Spec a = target_->target_preactivation(cb.spec(cb.index(spec_.true_symbol)));
    const Spec b = target_->target_preactivation(cb.spec(cb.index(spec_.false_symbol)));
    // Similarity 1 gives the true pattern, 0 the false one; the sign splits at 1/2.
    return axpy(b, axpy(a, b, -1.0f), static_cast<float>(s));
}

Spec Connection::compute_spec(const Mask* src_mask, bool from_stash) const {
    Spec out;
    compute_spec_into(src_mask, from_stash, out);
    return out;
}

void Connection::compute_spec_into(const Mask* src_mask, bool from_stash, Spec& out) const {
    if (!spectral_path_) throw Error("connection '" + name() + "' does not run on coefficients");
    if (spec_.kind == ConnKind::Compare) {
        out = spectral_compare(src_mask, from_stash);
        return;
    }
    const Spec& x = source_spec_ref(src_mask, from_stash, src_buf_);
    if (spec_.kind == ConnKind::Copy) target_->target_preactivation_into(x, out);
    else apply_coeffs_into(x, out);
}

std::pair<int, bool> Connection::learn_spectral(const Mask* src_mask, const Mask* tgt_mask, bool src_stash,
                                                bool tgt_stash) {
    if (spec_.kind == ConnKind::Copy || (spec_.kind == ConnKind::Compare && sources_.size() == 2))
        throw ValueError("connection '" + name() + "' is fixed and does not learn");
    const Spec x = source_spec(src_mask, src_stash);
    if (x.empty()) throw ValueError("connection '" + name() + "': cannot learn from an all-zero source pattern");
    ++stats_.learnings;
    if (spec_.kind == ConnKind::Compare) {
        stored_spec_ = x;
        stored_norm2_ = static_cast<float>(sources_[0]->basis()->norm2(x));
        learned_nnz_.insert(x.nnz());
        return note_key(hash_spec(x));
    }
    const double denom = sweights_->layout().norm2(x);
    if (spec_.decay > 0) sweights_->scale(static_cast<float>(1.0 - spec_.decay));
    Spec t = target_spec(*target_, tgt_stash);
    if (target_->spectral()) t = target_->target_preactivation(t);
    else if (!target_->discrete()) t = unit_spec(target_->target_preactivation(units_of(t, target_->size())));
    // r: the residual (store-erase) or the Hebbian target; the update is r k^T.
    Spec u = spec_.rule == Rule::StoreErase ? axpy(t, apply_coeffs(x), -1.0f)
                                            : scaled(t, static_cast<float>(spec_.rate));
    if (tgt_mask) {
        check_size(tgt_mask->n, target_->size(), [&] { return "target context mask of '" + name() + "'"; });
        if (target_->spectral()) {
            u = mask_spec(u, *target_, *tgt_mask);
        } else {
            Vec uv = units_of(u, target_->size());
            uv.array() *= tgt_mask->units().array();
            u = unit_spec(uv);
        }
    }
    if (lt_) short_term_update_spec(u, x, denom);
    else sweights_->add(x, scaled(u, static_cast<float>(1.0 / denom)));
    learned_nnz_.insert(x.nnz());
    return note_key(hash_spec(x));
}

void Connection::flash_spec(const std::vector<Spec>& X, const std::vector<Spec>& Y) {
    const std::string where = "flash into '" + name() + "'";
    if (!sweights_) throw ValueError(where + ": spectral flash needs spectral weights");
    if (lt_) throw ValueError(where + ": long-term memory is frozen (flash builds it before freeze_long_term)");
    if (X.size() != Y.size()) throw ShapeError(where + ": sources and targets differ in number");
    std::vector<Spec> T(Y.size());
    for (std::size_t p = 0; p < X.size(); ++p) {
        if (X[p].empty()) throw ValueError(where + ": source pattern " + std::to_string(p) + " is all zero");
        if (target_->spectral()) T[p] = target_->target_preactivation(Y[p]);
        else if (!target_->discrete()) T[p] = unit_spec(target_->target_preactivation(units_of(Y[p], target_->size())));
        else T[p] = Y[p];
    }
    if (spec_.decay > 0) sweights_->scale(static_cast<float>(std::pow(1.0 - spec_.decay, double(X.size()))));
    if (acc_.size() != target_->size()) acc_.resize(target_->size());
    if (spec_.rule == Rule::Hebbian) {
        for (std::size_t p = 0; p < X.size(); ++p)
            sweights_->add(X[p], scaled(T[p], static_cast<float>(spec_.rate / sweights_->layout().norm2(X[p]))));
    } else {
        sweights_->flash(X, T, acc_);
    }
    for (const Spec& x : X) {
        learned_nnz_.insert(x.nnz());
        note_key(hash_spec(x));
    }
    stats_.learnings += static_cast<long long>(X.size());
}

int Connection::converge_spectral(int max_iters) {
    // The state, its input and the next state live in buffers kept between converges.
    Spec& x = conv_x_;
    x = target_->output_spec();
    const uint64_t start_hash = hash_spec(x);
    // The key is the pair (weights version, budget): the two in one number (version x 64
    // + max_iters until issue 39) collide, e.g. converge(70) and, one learning event
    // later, converge(6), which then took the first one's end.
    const uint64_t version = sweights_->version();
    for (const Converged& m : memo_) {
        if (m.version == version && m.max_iters == max_iters && m.start_hash == start_hash && m.start == x) {
            stats_.activations += m.iters;
            converged_ = m.fixed;
            if (m.end != x) target_->set_output_spec(m.end);
            return m.iters;
        }
    }
    int it = 0;
    converged_ = false;
    if (acc_.size() != target_->size()) acc_.resize(target_->size());
    // Most converges end after one iteration; only a state still moving after two pays
    // for the cycle bookkeeping. The start is the target's output until the loop ends.
    CycleSkip<Spec> cycle;
    Spec& next = conv_next_;
    while (it < max_iters) {
        apply_coeffs_into(x, conv_h_);
        target_->activate_spec_into(conv_h_, next);
        ++it;
        ++stats_.activations;
        if (next == x) {
            converged_ = true;
            break;
        }
        if (it == 2) {
            cycle.remember(target_->output_spec(), start_hash, 0);
            cycle.remember(x, hash_spec(x), 1);
        }
        std::swap(x, next);
        if (it < 2) continue;
        if (cycle.skip(x, hash_spec(x), it, max_iters, stats_.activations)) break;
    }
    if (it > 1) {
        // Only converges that moved are worth remembering; keep the few latest.
        if (memo_.size() == 4) memo_.erase(memo_.begin());
        memo_.push_back({version, max_iters, start_hash, target_->output_spec(), x, it, converged_});
    }
    if (x != target_->output_spec()) target_->set_output_spec(x);
    return it;
}

// -- long- and short-term memory ----------------------------------------------------------

namespace {

// A source is new to long-term memory when at least this fraction of its squared norm
// lies outside the span of the long-term keys; otherwise it is one of them (relearned).
constexpr double kNovel = 1e-3;

// Solves G c = a for the Gram matrix of a set of keys (factored once).
struct GramSolver {
    Eigen::LDLT<Eigen::MatrixXd> ldlt;
    Eigen::MatrixXd pinv;  // when G is singular (keys that depend on each other)
    bool positive = false;

    void factor(const Eigen::MatrixXd& G) {
        ldlt.compute(G);
        positive = ldlt.info() == Eigen::Success && ldlt.isPositive() && ldlt.rcond() > 1e-12;
        if (!positive) pinv = Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(G).pseudoInverse();
    }
    Eigen::VectorXd solve(const Eigen::VectorXd& a) const { return positive ? Eigen::VectorXd(ldlt.solve(a)) : Eigen::VectorXd(pinv * a); }
};

}  // namespace

struct Connection::LongTerm {
    // What the connection held when it was frozen.
    std::optional<Weights> weights;
    std::optional<SpectralWeights> sweights;
    // Dense and low-rank route: the distinct long-term keys and their Gram matrix.
    std::vector<Bits> keys;
    GramSolver gram;
    // Spectral route: long-term terms in groups that share coefficients (orthogonal codes
    // make nearly every group a single term); a group's Gram matrix for the others.
    std::vector<int> group_of;
    std::vector<std::vector<int>> groups;
    std::vector<GramSolver> group_gram;
    std::vector<double> norm2;  // per term: |key|^2
    // Symbolic tables, pattern ids and a compare's stored pattern.
    FlatMap<SymEntry> table;
    std::vector<IdSet> seen;
    IdSet attractors;
    FlatMap<int> ids;
    int sym_stored = kJunk;
    Vec stored;
    float stored_norm2 = 0.0f;
    Spec stored_spec;
};

Connection::~Connection() = default;

void Connection::record_key(const Bits& xb) {
    if (lt_) return;
    const uint64_t h = hash_bits(xb);
    auto& same = key_index_[h];
    for (int k : same)
        if (keys_[k] == xb) return;
    same.push_back(static_cast<int>(keys_.size()));
    keys_.push_back(xb);
}

int Connection::long_term_keys() const {
    if (!lt_) return 0;
    if (lt_->sweights) return lt_->sweights->rank();
    return static_cast<int>(lt_->keys.size());
}

void Connection::freeze_long_term() {
    if (lt_) return;
    auto lt = std::make_unique<LongTerm>();
    if (weights_) {
        lt->weights = weights_->clone();
        lt->keys = std::move(keys_);
        const Eigen::Index K = static_cast<Eigen::Index>(lt->keys.size());
        if (K > 0) {
            Eigen::MatrixXd G(K, K);
#pragma omp parallel for schedule(dynamic, 16)
            for (Eigen::Index i = 0; i < K; ++i)
                for (Eigen::Index j = 0; j <= i; ++j) G(i, j) = G(j, i) = dot(lt->keys[i], lt->keys[j]);
            lt->gram.factor(G);
        }
    }
    keys_.clear();
    key_index_.clear();
    if (sweights_) {
        lt->sweights = *sweights_;
        const SpectralWeights& w = *lt->sweights;
        const int T = w.rank();
        std::vector<int> parent(T);
        for (int t = 0; t < T; ++t) parent[t] = t;
        auto find = [&](int a) {
            while (parent[a] != a) a = parent[a] = parent[parent[a]];
            return a;
        };
        std::vector<int> near;
        lt->norm2.resize(T);
        for (int t = 0; t < T; ++t) {
            lt->norm2[t] = w.layout().norm2(w.term_source(t));
            w.overlapping(w.term_source(t), near);
            for (int o : near) parent[find(o)] = find(t);
        }
        lt->group_of.assign(T, -1);
        for (int t = 0; t < T; ++t) {
            const int root = find(t);
            if (lt->group_of[root] < 0) {
                lt->group_of[root] = static_cast<int>(lt->groups.size());
                lt->groups.emplace_back();
            }
            lt->group_of[t] = lt->group_of[root];
            lt->groups[lt->group_of[t]].push_back(t);
        }
        lt->group_gram.resize(lt->groups.size());
        for (std::size_t g = 0; g < lt->groups.size(); ++g) {
            const auto& m = lt->groups[g];
            if (m.size() < 2) continue;
            const Eigen::Index n = static_cast<Eigen::Index>(m.size());
            Eigen::MatrixXd G(n, n);
            for (Eigen::Index a = 0; a < n; ++a)
                for (Eigen::Index b = 0; b <= a; ++b)
                    G(a, b) = G(b, a) = w.layout().dot(w.term_source(m[a]), w.term_source(m[b]));
            lt->group_gram[g].factor(G);
        }
    }
    lt->table = table_;
    lt->seen = seen_;
    lt->attractors = attractors_;
    lt->ids = ids_;
    lt->sym_stored = sym_stored_;
    lt->stored = stored_;
    lt->stored_norm2 = stored_norm2_;
    lt->stored_spec = stored_spec_;
    lt_ = std::move(lt);
}

void Connection::clear_short_term() {
    if (!lt_) throw Error("connection '" + name() + "' has no short-term memory: freeze_long_term() first");
    if (lt_->weights) weights_ = lt_->weights->clone();
    if (lt_->sweights) sweights_ = *lt_->sweights;
    table_ = lt_->table;
    seen_ = lt_->seen;
    attractors_ = lt_->attractors;
    ids_ = lt_->ids;
    sym_stored_ = lt_->sym_stored;
    stored_ = lt_->stored;
    stored_norm2_ = lt_->stored_norm2;
    stored_spec_ = lt_->stored_spec;
    memo_.clear();
    diag_of_ = nullptr;  // the restored weights may repeat a version number
    // and their terms' places: the dense targets' units the lesioned product keeps by
    // term are of terms that are gone.
    les_.unit_u.clear();
    les_.unit_u_changes.clear();
    converged_ = true;
}

void Connection::short_term_update(const Vec& r, const Mask* tgt_mask, const Vec& x, const Bits& xb, double denom) {
    const LongTerm& L = *lt_;
    Weights& w = *weights_;
    const Eigen::Index K = static_cast<Eigen::Index>(L.keys.size());
    if (K == 0) {
        w.add_outer(r / static_cast<float>(denom), tgt_mask, x, w.is_dense() ? nullptr : &xb);
        return;
    }
    // a: the source's overlaps with the long-term keys; c: its coordinates in their span.
    Eigen::VectorXd a(K);
#pragma omp parallel for schedule(static) if (K * xb.words() > (1 << 16))
    for (Eigen::Index l = 0; l < K; ++l) a[l] = dot(L.keys[l], xb);
    const Eigen::VectorXd c = L.gram.solve(a);
    const double novel = denom - a.dot(c);
    double self;
    Eigen::VectorXd coef;
    if (novel > kNovel * denom) {
        // k = (x - X c) / |n|^2: orthogonal to every long-term key, k . x = 1.
        self = 1.0 / novel;
        coef = -c / novel;
    } else {
        // x is (a combination of) long-term keys: k = X G^-1 c / |c|^2, its dual vector.
        self = 0.0;
        coef = L.gram.solve(c) / c.squaredNorm();
    }
    if (w.is_dense()) {
        Vec k = static_cast<float>(self) * x;
        for (Eigen::Index l = 0; l < K; ++l)
            if (coef[l] != 0.0) k += static_cast<float>(coef[l]) * unpack(L.keys[l]);
        w.add_outer(r, tgt_mask, k, nullptr);
        return;
    }
    if (self != 0.0) w.add_outer(r * static_cast<float>(self), tgt_mask, x, &xb);
    for (Eigen::Index l = 0; l < K; ++l) {
        if (coef[l] == 0.0) continue;
        const Vec kl = unpack(L.keys[l]);
        w.add_outer(r * static_cast<float>(coef[l]), tgt_mask, kl, &L.keys[l]);
        if (w.is_dense()) {
            // The store turned dense on the way: finish with one dense update.
            Vec rest = Vec::Zero(x.size());
            for (Eigen::Index m = l + 1; m < K; ++m)
                if (coef[m] != 0.0) rest += static_cast<float>(coef[m]) * unpack(L.keys[m]);
            w.add_outer(r, tgt_mask, rest, nullptr);
            return;
        }
    }
}

void Connection::short_term_update_spec(const Spec& r, const Spec& x, double denom) {
    const LongTerm& L = *lt_;
    std::vector<int> near;
    if (L.sweights && L.sweights->rank() > 0) L.sweights->overlapping(x, near);
    if (near.empty()) {
        sweights_->add(x, scaled(r, static_cast<float>(1.0 / denom)));
        return;
    }
    // The groups of long-term keys the source touches; groups share no coefficients, so
    // the projection onto the long-term span is the sum of the groups' projections.
    std::vector<int> touched;
    for (int t : near)
        if (std::find(touched.begin(), touched.end(), L.group_of[t]) == touched.end()) touched.push_back(L.group_of[t]);
    const SpectralWeights& w = *L.sweights;
    std::vector<std::pair<int, double>> cs;  // (term, coordinate c)
    std::vector<Eigen::VectorXd> cg(touched.size());
    double proj = 0.0;
    for (std::size_t i = 0; i < touched.size(); ++i) {
        const auto& m = L.groups[touched[i]];
        Eigen::VectorXd a(static_cast<Eigen::Index>(m.size()));
        for (std::size_t j = 0; j < m.size(); ++j) a[static_cast<Eigen::Index>(j)] = w.layout().dot(x, w.term_source(m[j]));
        cg[i] = m.size() == 1 ? Eigen::VectorXd(a / L.norm2[m[0]]) : L.group_gram[touched[i]].solve(a);
        proj += a.dot(cg[i]);
    }
    const double novel = denom - proj;
    if (novel > kNovel * denom) {
        sweights_->add(x, scaled(r, static_cast<float>(1.0 / novel)));
        for (std::size_t i = 0; i < touched.size(); ++i) {
            const auto& m = L.groups[touched[i]];
            for (std::size_t j = 0; j < m.size(); ++j)
                if (cg[i][static_cast<Eigen::Index>(j)] != 0.0)
                    sweights_->add(w.term_source(m[j]), scaled(r, static_cast<float>(-cg[i][static_cast<Eigen::Index>(j)] / novel)));
        }
        return;
    }
    double cc = 0.0;
    for (const auto& v : cg) cc += v.squaredNorm();
    for (std::size_t i = 0; i < touched.size(); ++i) {
        const auto& m = L.groups[touched[i]];
        const Eigen::VectorXd g = m.size() == 1 ? Eigen::VectorXd(cg[i] / L.norm2[m[0]]) : L.group_gram[touched[i]].solve(cg[i]);
        for (std::size_t j = 0; j < m.size(); ++j)
            if (g[static_cast<Eigen::Index>(j)] != 0.0)
                sweights_->add(w.term_source(m[j]), scaled(r, static_cast<float>(g[static_cast<Eigen::Index>(j)] / cc)));
    }
}

// -- weights as the machine reads them: both stores, through the lesion ------------------

void Connection::apply_units(const Vec& x, const Bits* xb, Vec& y, bool long_term_only) const {
    const Weights& w = long_term_only && lt_ && lt_->weights ? *lt_->weights : *weights_;
    if (lesion_.active()) w.apply_lesioned(x, xb, lesion_, y);
    else w.apply(x, xb, y);
}

Spec Connection::apply_coeffs(const Spec& x, bool long_term_only) const {
    Spec out;
    apply_coeffs_into(x, out, long_term_only);
    return out;
}

void Connection::apply_coeffs_into(const Spec& x, Spec& out, bool long_term_only) const {
    const SpectralWeights& w = long_term_only && lt_ && lt_->sweights ? *lt_->sweights : *sweights_;
    if (acc_.size() != target_->size()) acc_.resize(target_->size());
    if (!lesion_.active()) {
        if (w.apply_one_term(x, out)) return;
        w.apply(x, acc_);
        acc_.take_into(out);
        return;
    }
    apply_lesioned_coeffs(w, x, out);
}

// The lesioned product on the spectral route. A removed synapse is a unit-space notion
// and a random set of units has every coefficient of its block, so the product cannot
// stay sparse; it is computed as what each term gives minus what the removed synapses
// carried: for target unit i of class c,
//   y_i = sum_t u_t,i (z_t - g_t,c) - diag_i x_i [i's own synapse not cut],
// z_t the overlap of term t's source with x, g_t,c its overlap with d_c, the spectrum
// of x on c's cut units. On a source block where x has few coefficients,
// d_c[p] = (1/B) sum_q x_q K_c[p ^ q], K_c the plain Hadamard spectrum of c's cut units
// in that block (a table made once per block a source reaches), so a term costs one
// table row (all classes) per coefficient it shares a block with x, whatever the cut;
// where x has many, d_c comes from one transform per class. Then, by the term's target:
// a target with few coefficients adds z_t u_t to a sparse sum (the intact product of
// those terms) and g_t,c u_t to a per-class sum at its coefficients, which goes to
// units on each class's own units by a table of the block's few Walsh functions
// (namespace patterns: one row a block, the same rows in every block) or else one
// transform per class and block; a target with many (learned through the lesion: the
// error it corrects is everywhere) goes by units, cached in class order, each class's
// run times its own z_t - g_t,c: T floats a term instead of classes x T. The units
// are analysed once per target block and added to the sparse sum.
// Its cost follows the terms that share a block with x, not the classes' masked
// sources through every term and back as before (issue 39): measured in
// docs/experiments/memory.md. What remains is a lesion's own: an exact product of a
// network whose removed synapses touch every stored pattern, and whose learned targets
// are dense.
void Connection::apply_lesioned_coeffs(const SpectralWeights& w, const Spec& x, Spec& out) const {
    const Lesion& les = lesion_;
    const int C = les.colours;
    const Basis& sb = *sources_[0]->basis();
    const int B = sb.block(), sshift = sb.shift();
    const Basis* tb = target_->spectral() ? target_->basis() : nullptr;
    const int T = target_->size();
    const int TB = tb ? tb->block() : T;  // a dense target: one block of all units
    const int tshift = tb ? tb->shift() : 0;
    LesionScratch& s = les_;
    if (acc_.size() != T) acc_.resize(T);
    out.clear();
    if (x.empty()) return;
    block_ranges(x, sshift, s.live);
    const int nblocks = source_size_ / B;
    if (static_cast<int>(s.slot.size()) != nblocks) s.slot.assign(static_cast<std::size_t>(nblocks), -1);
    if (cut_spectra_.size() != static_cast<std::size_t>(nblocks)) cut_spectra_.assign(static_cast<std::size_t>(nblocks), {});
    if (s.dense.size() < s.live.size()) s.dense.resize(s.live.size());
    s.tmp.resize(static_cast<std::size_t>(std::max(B, TB)));
    const std::vector<int>& Q = w.source_support();
    for (std::size_t k = 0; k < s.live.size(); ++k) {
        const BlockRange& r = s.live[k];
        const int base = r.block * B;
        s.slot[static_cast<std::size_t>(r.block)] = static_cast<int>(k);
        const auto q0 = std::lower_bound(Q.begin(), Q.end(), base);
        const auto q1 = std::lower_bound(q0, Q.end(), base + B);
        // Few coefficients of x here: d_c from the cut spectra (nnz x |Q| table rows);
        // many: one transform per class of x's units on the cut (B log B each).
        const double sparse_cost = static_cast<double>(r.hi - r.lo) * static_cast<double>(q1 - q0);
        const double dense_cost = static_cast<double>(B) * (sshift + 1);
        std::vector<float>& D = s.dense[k];
        if (sparse_cost <= dense_cost) {
            D.clear();
            std::vector<float>& K = cut_spectra_[static_cast<std::size_t>(r.block)];
            if (K.empty()) {
                K.assign(static_cast<std::size_t>(B) * C, 0.0f);
                for (int c = 0; c < C; ++c) {
                    std::fill(s.tmp.begin(), s.tmp.begin() + B, 0.0f);
                    const std::vector<int>& cut = les.cut[static_cast<std::size_t>(c)];
                    for (auto j = std::lower_bound(cut.begin(), cut.end(), base); j != cut.end() && *j < base + B; ++j)
                        s.tmp[static_cast<std::size_t>(*j - base)] = 1.0f;
                    fwht(s.tmp.data(), B);
                    for (int h = 0; h < B; ++h) K[static_cast<std::size_t>(h) * C + c] = s.tmp[static_cast<std::size_t>(h)];
                }
            }
            continue;
        }
        D.assign(static_cast<std::size_t>(B) * C, 0.0f);
        std::vector<float> xu(static_cast<std::size_t>(B));
        sb.synthesise_block(r.block, x, r.lo, r.hi, xu.data());
        for (int c = 0; c < C; ++c) {
            std::fill(s.tmp.begin(), s.tmp.begin() + B, 0.0f);
            const std::vector<int>& cut = les.cut[static_cast<std::size_t>(c)];
            for (auto j = std::lower_bound(cut.begin(), cut.end(), base); j != cut.end() && *j < base + B; ++j)
                s.tmp[static_cast<std::size_t>(*j - base)] = xu[static_cast<std::size_t>(*j - base)];
            sb.analyse_dense_block(r.block, s.tmp.data());
            for (int h = 0; h < B; ++h) D[static_cast<std::size_t>(h) * C + c] = s.tmp[static_cast<std::size_t>(h)];
        }
    }
    // Each term's overlap with x (z[t]) and with every class's removed source
    // (g[t * C + c]), in one pass over its coefficients in x's blocks.
    const int R = w.rank();
    s.g.assign(static_cast<std::size_t>(R) * C, 0.0f);
    s.z.assign(static_cast<std::size_t>(R), 0.0f);
    const float inv = 1.0f / static_cast<float>(B);
    const float scale = w.current_scale();
    std::vector<char> hit(static_cast<std::size_t>(R), 0);
    for (int t = 0; t < R; ++t) {
        const SpectralWeights::TermView v = w.term_view(t);
        float* g = s.g.data() + static_cast<std::size_t>(t) * C;
        bool any = false;
        float zt = 0.0f;
        for (std::size_t k = 0; k < v.xn; ++k) {
            const int i = v.xi[k];
            const int sl = s.slot[static_cast<std::size_t>(i >> sshift)];
            if (sl < 0) continue;
            any = true;
            const float wt = v.xv[k] * inv * scale;
            const int il = i & (B - 1);
            const std::vector<float>& D = s.dense[static_cast<std::size_t>(sl)];
            const BlockRange& r = s.live[static_cast<std::size_t>(sl)];
            if (!D.empty()) {
                const float* d = D.data() + static_cast<std::size_t>(il) * C;
                for (int c = 0; c < C; ++c) g[c] += wt * d[c];
                const auto xb = x.idx.begin();
                const auto at = std::lower_bound(xb + static_cast<std::ptrdiff_t>(r.lo), xb + static_cast<std::ptrdiff_t>(r.hi), i);
                if (at != xb + static_cast<std::ptrdiff_t>(r.hi) && *at == i) zt += wt * x.val[static_cast<std::size_t>(at - xb)];
                continue;
            }
            const float* K = cut_spectra_[static_cast<std::size_t>(r.block)].data();
            const int base = r.block * B;
            for (std::size_t p = r.lo; p < r.hi; ++p) {
                if (x.idx[p] == i) zt += wt * x.val[p];
                const float f = wt * x.val[p] * inv;
                const float* kr = K + static_cast<std::size_t>(il ^ (x.idx[p] - base)) * C;
                for (int c = 0; c < C; ++c) g[c] += f * kr[c];
            }
        }
        hit[static_cast<std::size_t>(t)] = any;
        s.z[static_cast<std::size_t>(t)] = zt;
    }
    // A term whose target has few coefficients goes by coefficients: what W d_c writes,
    // per class, at the places of the coefficients such terms write (e[place * C + c]),
    // then to units block by block. One with many (a target learned through the lesion:
    // its error is everywhere) goes by units: its target's units in class order, cached,
    // each class's run times that class's overlap (T a term, where coefficients would
    // cost classes x T).
    if (s.units.size() != static_cast<std::size_t>(T)) {
        s.units.assign(static_cast<std::size_t>(T), 0.0f);
        s.mark.assign(static_cast<std::size_t>(T), 0);
        s.place.assign(static_cast<std::size_t>(T), -1);
    }
    if (s.of != &w) {
        s.unit_u.clear();
        s.unit_u_changes.clear();
        s.of = &w;
    }
    if (s.unit_u.size() < static_cast<std::size_t>(R)) {
        s.unit_u.resize(static_cast<std::size_t>(R));
        s.unit_u_changes.resize(static_cast<std::size_t>(R), 0);
    }
    auto dense_term = [&](std::size_t un) { return un * 4 > static_cast<std::size_t>(T); };
    std::vector<int>& SU = s.sparse_support;
    SU.clear();
    bool any_dense = false;
    for (int t = 0; t < R; ++t) {
        if (!hit[static_cast<std::size_t>(t)]) continue;
        const SpectralWeights::TermView v = w.term_view(t);
        if (dense_term(v.un)) {
            any_dense = true;
            continue;
        }
        for (std::size_t k = 0; k < v.un; ++k)
            if (!s.mark[static_cast<std::size_t>(v.ui[k])]) {
                s.mark[static_cast<std::size_t>(v.ui[k])] = 1;
                SU.push_back(v.ui[k]);
            }
    }
    std::sort(SU.begin(), SU.end());
    for (std::size_t p = 0; p < SU.size(); ++p) {
        s.place[static_cast<std::size_t>(SU[p])] = static_cast<int>(p);
        s.mark[static_cast<std::size_t>(SU[p])] = 0;
    }
    s.e.assign(SU.size() * static_cast<std::size_t>(C), 0.0f);
    if (any_dense) s.permuted.assign(static_cast<std::size_t>(T), 0.0f);
    for (int t = 0; t < R; ++t) {
        if (!hit[static_cast<std::size_t>(t)]) continue;
        const SpectralWeights::TermView v = w.term_view(t);
        const float* g = s.g.data() + static_cast<std::size_t>(t) * C;
        if (dense_term(v.un)) {
            std::vector<float>& uu = s.unit_u[static_cast<std::size_t>(t)];
            if (uu.empty() || s.unit_u_changes[static_cast<std::size_t>(t)] != v.changes) {
                Spec u;
                u.idx.assign(v.ui, v.ui + v.un);
                u.val.assign(v.uv, v.uv + v.un);
                Vec units;
                if (tb) {
                    units = tb->synthesise(u);
                } else {
                    units = Vec::Zero(T);
                    for (std::size_t k = 0; k < v.un; ++k) units[v.ui[k]] = v.uv[k];
                }
                uu.resize(static_cast<std::size_t>(T));
                for (int k = 0; k < T; ++k) uu[static_cast<std::size_t>(k)] = units[perm_[static_cast<std::size_t>(k)]];
                s.unit_u_changes[static_cast<std::size_t>(t)] = v.changes;
            }
            const float zt = s.z[static_cast<std::size_t>(t)];
            for (int c = 0; c < C; ++c) {
                const float a = zt - g[c];
                if (a == 0.0f) continue;
                float* pr = s.permuted.data();
                const float* ur = uu.data();
                for (int k = seg_[static_cast<std::size_t>(c)]; k < seg_[static_cast<std::size_t>(c) + 1]; ++k) pr[k] += a * ur[k];
            }
            continue;
        }
        if (s.z[static_cast<std::size_t>(t)] != 0.0f) acc_.add(v.ui, v.uv, v.un, s.z[static_cast<std::size_t>(t)]);
        for (std::size_t k = 0; k < v.un; ++k) {
            float* e = s.e.data() + static_cast<std::size_t>(s.place[static_cast<std::size_t>(v.ui[k])]) * C;
            const float a = v.uv[k];
            for (int c = 0; c < C; ++c) e[c] += g[c] * a;
        }
    }
    const std::vector<int>& U = SU;
    // The removed part in target units, per target block that has some.
    const int ntblocks = T / TB;
    if (static_cast<int>(s.tslot.size()) != ntblocks) s.tslot.assign(static_cast<std::size_t>(ntblocks), -1);
    s.tblocks.clear();
    auto buffer = [&](int t) -> float* {
        int& sl = s.tslot[static_cast<std::size_t>(t)];
        if (sl < 0) {
            sl = 1;
            s.tblocks.push_back(t);
        }
        return s.units.data() + static_cast<std::size_t>(t) * TB;
    };
    if (any_dense) {
        for (int t = 0; t < ntblocks; ++t) buffer(t);
        for (int k = 0; k < T; ++k) s.units[static_cast<std::size_t>(perm_[static_cast<std::size_t>(k)])] = s.permuted[static_cast<std::size_t>(k)];
    }
    const std::vector<int>& colour = les.target_colour;
    const float tinv = 1.0f / static_cast<float>(TB);
    for (std::size_t p0 = 0; p0 < U.size();) {
        const int t = U[p0] >> tshift;
        const int base = t * TB;
        std::size_t p1 = p0;
        while (p1 < U.size() && U[p1] < base + TB) ++p1;
        const std::size_t L = p1 - p0;
        float* yb = buffer(t);
        if (!tb) {
            for (std::size_t p = p0; p < p1; ++p)
                yb[U[p] - base] -= s.e[p * C + static_cast<std::size_t>(colour[static_cast<std::size_t>(U[p])])];
        } else if (static_cast<double>(L) * 4.0 <= static_cast<double>(C) * (tshift + 1)) {
            // A table of the block's L Walsh functions on its units (kept while the next
            // block has the same rows), each unit the dot product of its class's values.
            bool same = s.table_rows.size() == L;
            for (std::size_t l = 0; same && l < L; ++l) same = s.table_rows[l] == U[p0 + l] - base;
            if (!same) {
                s.table_rows.resize(L);
                for (std::size_t l = 0; l < L; ++l) s.table_rows[l] = U[p0 + l] - base;
                s.table.resize(static_cast<std::size_t>(TB) * L);
                for (int i = 0; i < TB; ++i)
                    for (std::size_t l = 0; l < L; ++l)
                        s.table[static_cast<std::size_t>(i) * L + l] =
                            (__builtin_popcount(static_cast<unsigned>(s.table_rows[l] & i)) & 1) ? -1.0f : 1.0f;
            }
            s.et.resize(static_cast<std::size_t>(C) * L);
            for (std::size_t l = 0; l < L; ++l)
                for (int c = 0; c < C; ++c) s.et[static_cast<std::size_t>(c) * L + l] = s.e[(p0 + l) * C + c];
            for (int i = 0; i < TB; ++i) {
                const float* row = s.table.data() + static_cast<std::size_t>(i) * L;
                const float* ec = s.et.data() + static_cast<std::size_t>(colour[static_cast<std::size_t>(base + i)]) * L;
                float v = 0.0f;
                for (std::size_t l = 0; l < L; ++l) v += ec[l] * row[l];
                yb[i] -= tb->sign(base + i) * (v * tinv);
            }
        } else {
            for (int c = 0; c < C; ++c) {
                const std::vector<int>& rows = les.rows[static_cast<std::size_t>(c)];
                const auto r0 = std::lower_bound(rows.begin(), rows.end(), base);
                const auto r1 = std::lower_bound(r0, rows.end(), base + TB);
                if (r0 == r1) continue;
                std::fill(s.tmp.begin(), s.tmp.begin() + TB, 0.0f);
                for (std::size_t p = p0; p < p1; ++p) s.tmp[static_cast<std::size_t>(U[p] - base)] = s.e[p * C + c];
                tb->synthesise_dense_block(t, s.tmp.data());
                for (auto i = r0; i != r1; ++i) yb[*i - base] -= s.tmp[static_cast<std::size_t>(*i - base)];
            }
        }
        p0 = p1;
    }
    if (spec_.kind == ConnKind::Auto && !w.diagonal().empty()) {
        // No self-synapses: -diag_i x_i on every unit of x's blocks, except where the
        // lesion already cut i's own synapse (source = target, B = TB).
        if (diag_of_ != &w || diag_version_ != w.version()) {
            diag_units_ = w.diagonal_units();
            diag_of_ = &w;
            diag_version_ = w.version();
        }
        std::vector<float> xu(static_cast<std::size_t>(B));
        for (const BlockRange& r : s.live) {
            const int base = r.block * B;
            sb.synthesise_block(r.block, x, r.lo, r.hi, xu.data());
            float* yb = buffer(r.block);
            const float* d = diag_units_.data() + base;
            for (int j = 0; j < B; ++j) yb[j] -= d[j] * xu[static_cast<std::size_t>(j)];
            for (auto i = std::lower_bound(self_cut_.begin(), self_cut_.end(), base); i != self_cut_.end() && *i < base + B; ++i)
                yb[*i - base] += d[*i - base] * xu[static_cast<std::size_t>(*i - base)];
        }
    }
    // Analysed block by block (ascending), added to the sparse terms' intact product.
    std::sort(s.tblocks.begin(), s.tblocks.end());
    s.corr.clear();
    for (int t : s.tblocks) {
        const float* yb = s.units.data() + static_cast<std::size_t>(t) * TB;
        if (tb) {
            tb->analyse_block(t, yb, s.corr);
        } else {
            for (int i = 0; i < TB; ++i)
                if (yb[i] != 0.0f) s.corr.push(i, yb[i]);
        }
    }
    for (int t : s.tblocks) {
        s.tslot[static_cast<std::size_t>(t)] = -1;
        std::fill(s.units.begin() + static_cast<std::ptrdiff_t>(t) * TB, s.units.begin() + static_cast<std::ptrdiff_t>(t + 1) * TB, 0.0f);
    }
    for (int i : SU) s.place[static_cast<std::size_t>(i)] = -1;
    for (const BlockRange& r : s.live) s.slot[static_cast<std::size_t>(r.block)] = -1;
    acc_.take_into(s.intact);
    const Spec& a = s.intact;
    const Spec& b = s.corr;
    std::size_t i = 0, j = 0;
    while (i < a.nnz() || j < b.nnz()) {
        int k;
        float v;
        if (j == b.nnz() || (i < a.nnz() && a.idx[i] < b.idx[j])) {
            k = a.idx[i];
            v = a.val[i++];
        } else if (i == a.nnz() || b.idx[j] < a.idx[i]) {
            k = b.idx[j];
            v = b.val[j++];
        } else {
            k = a.idx[i];
            v = a.val[i++] + b.val[j++];
        }
        if (v != 0.0f) out.push(k, v);
    }
}

void Connection::set_lesion(double fraction, uint64_t seed, int colours) {
    if (!has_weights()) throw ValueError("connection '" + name() + "' has no weights to remove");
    if (sources_.size() != 1) throw ValueError("connection '" + name() + "': a lesion needs a single source region");
    lesion_ = Lesion::make(target_->size(), source_size_, fraction, colours, seed, spec_.kind == ConnKind::Auto,
                           !spectral_path_, "lesion of connection '" + name() + "'");
    cut_spectra_.clear();
    self_cut_.clear();
    les_.unit_u.clear();
    les_.unit_u_changes.clear();
    perm_.clear();
    seg_.assign(1, 0);
    for (const std::vector<int>& rows : lesion_.rows) {
        perm_.insert(perm_.end(), rows.begin(), rows.end());
        seg_.push_back(static_cast<int>(perm_.size()));
    }
    if (spec_.kind == ConnKind::Auto && lesion_.active())
        for (int i = 0; i < target_->size(); ++i)
            if (lesion_.removes(i, i)) self_cut_.push_back(i);
    memo_.clear();
}

std::vector<int> Connection::recall_probe(const std::vector<int>& symbols, double flip, uint64_t seed, int max_iters,
                                          bool long_term_only) const {
    const std::string where = "recall probe of '" + name() + "'";
    if (symbolic_) throw ValueError(where + ": the emulator stores symbols, not patterns to recall");
    if (spec_.kind != ConnKind::Auto) throw ValueError(where + ": needs an auto-associative connection");
    if (target_->activation() != Activation::Sign) throw ValueError(where + ": needs a sign region");
    if (!(flip >= 0.0 && flip <= 1.0)) throw ValueError(where + ": the flipped fraction must be in [0, 1]");
    const Region& r = *target_;
    const int n = r.size();
    const int flips = static_cast<int>(std::lround(flip * n));
    Rng rng(seed);
    std::vector<int> order(n);
    std::vector<int> out;
    out.reserve(symbols.size());
    Vec h, next;
    Bits xb;
    for (int s : symbols) {
        if (s < 0 || s >= r.codebook().size()) throw UnknownName(where + ": no symbol " + std::to_string(s));
        const Vec p = r.codebook().pattern(s);
        Vec cue = p;
        for (int i = 0; i < n; ++i) order[i] = i;
        for (int i = 0; i < flips; ++i) {
            const int j = i + static_cast<int>(rng.next() % static_cast<uint64_t>(n - i));
            std::swap(order[i], order[j]);
            cue[order[i]] = -cue[order[i]];
        }
        if (spectral_path_) {
            Spec x = r.basis()->analyse(cue);
            for (int it = 0; it < max_iters; ++it) {
                Spec nx = r.activate_spec(apply_coeffs(x, long_term_only));
                if (nx == x) break;
                x = std::move(nx);
            }
            out.push_back(r.basis()->synthesise(x) == p ? 1 : 0);
            continue;
        }
        Vec x = cue;
        for (int it = 0; it < max_iters; ++it) {
            h = Vec::Zero(n);
            if (!weights_->is_dense()) pack_unchecked(x, xb);
            apply_units(x, weights_->is_dense() ? nullptr : &xb, h, long_term_only);
            r.activate_into(h, next);
            if (next == x) break;
            x.swap(next);
        }
        out.push_back(x == p ? 1 : 0);
    }
    return out;
}

}  // namespace nc
