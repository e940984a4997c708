// Symbolic (emulated) mode of regions and connections: the same machine with every
// pattern replaced by an id and every weight matrix by its table of associations.
#include "neuroceril/connection.hpp"

namespace nc {

namespace {

uint64_t make_key(const int* ids, std::size_t n, int ctx) {
    uint64_t h = 0x51ed270b27a3c4f1ULL;
    for (std::size_t i = 0; i < n; ++i) h = hash_mix(h, static_cast<uint64_t>(static_cast<int64_t>(ids[i])));
    return hash_mix(h, static_cast<uint64_t>(static_cast<int64_t>(ctx)) + 7);
}

// The sources' ids (their states or their stashes), on the stack for the usual few
// sources: a lookup or a learning event allocates nothing.
class SourceIds {
public:
    SourceIds(const std::vector<Region*>& sources, bool stash) : n_(sources.size()) {
        if (n_ > 8) {
            big_.resize(n_);
            v_ = big_.data();
        }
        for (std::size_t i = 0; i < n_; ++i) v_[i] = stash ? sources[i]->stash_id() : sources[i]->state_id();
    }
    SourceIds(const SourceIds&) = delete;
    SourceIds& operator=(const SourceIds&) = delete;
    int* data() { return v_; }

private:
    std::size_t n_;
    int small_[8] = {};
    std::vector<int> big_;
    int* v_ = small_;
};

}  // namespace

void Region::drive_id(int id) {
    if (sym_pending_ != kNoInput && sym_pending_ != id)
        throw Error("region '" + name() + "' is driven by two different inputs in one timestep (" +
                    id_name(sym_pending_) + " and " + id_name(id) + "); the machine must drive a region once per step");
    sym_pending_ = id;
}

bool Region::cycle_id() {
    if (sym_pending_ == kNoInput) return false;
    const bool changed = sym_pending_ != sym_id_;
    sym_id_ = sym_pending_;
    sym_pending_ = kNoInput;
    return changed;
}

std::string Region::id_name(int id) const {
    if (id >= kRuntimeBase) return "#" + std::to_string(id - kRuntimeBase);
    if (id >= 0 && id < codebook_->size()) return codebook_->symbol(id);
    return "?";
}

std::pair<int, bool> Connection::note_key(uint64_t key) {
    const auto [id, fresh] = ids_.emplace(key, static_cast<int>(ids_.size()));
    if (fresh) ++stats_.patterns;
    return {*id, fresh};
}

int Connection::sym_compute(int ctx_id, bool from_stash) const {
    const std::size_t n = sources_.size();
    SourceIds ids(sources_, from_stash);
    int* v = ids.data();
    if (spec_.kind == ConnKind::Copy) return v[0];
    if (spec_.kind == ConnKind::Compare) {
        // Junk matches nothing: a random pattern is far from any stored one.
        const int other = n == 2 ? v[1] : sym_stored_;
        const bool same = v[0] != kJunk && v[0] == other;
        return target_->codebook().index(same ? spec_.true_symbol : spec_.false_symbol);
    }
    if (seen_.size() != n) return kJunk;  // nothing learned yet
    if (const SymEntry* e = table_.find(make_key(v, n, ctx_id))) return e->target;
    bool replaced = false;
    // Junk, like an id never seen, is (nearly) orthogonal to every learned key.
    for (std::size_t i = 0; i < n; ++i) {
        if (v[i] == kJunk || !seen_[i].contains(v[i])) {
            v[i] = kAbsent;
            replaced = true;
        }
    }
    if (replaced) {
        if (const SymEntry* e = table_.find(make_key(v, n, ctx_id))) return e->target;
    }
    return kJunk;
}

void Connection::sym_activate(int ctx_id) {
    target_->drive_id(sym_compute(ctx_id, false));
    ++stats_.activations;
}

std::pair<int, bool> Connection::sym_learn(int ctx_id, bool src_stash, bool tgt_stash) {
    ++stats_.learnings;
    const std::size_t n = sources_.size();
    SourceIds ids(sources_, src_stash);
    int* v = ids.data();
    if (spec_.kind == ConnKind::Copy || (spec_.kind == ConnKind::Compare && n == 2))
        throw ValueError("connection '" + name() + "' is fixed and does not learn");
    const uint64_t key = make_key(v, n, ctx_id);
    if (spec_.kind == ConnKind::Compare) {
        sym_stored_ = v[0];
        return note_key(key);
    }
    if (spec_.rule != Rule::StoreErase)
        throw Error("connection '" + name() + "': symbolic mode models store-erase learning only");
    const int target = tgt_stash ? target_->stash_id() : target_->state_id();
    if (seen_.size() != n) seen_.resize(n);
    for (std::size_t i = 0; i < n; ++i) seen_[i].insert(v[i]);
    if (spec_.kind == ConnKind::Auto) attractors_.insert(target);
    return sym_store(key, target);
}

std::pair<int, bool> Connection::sym_store(uint64_t key, int target) {
    const auto [e, fresh] = table_.emplace(key, {target, static_cast<int>(table_.size())});
    if (fresh) ++stats_.patterns;
    else e->target = target;
    return {e->id, fresh};
}

int Connection::sym_converge() {
    if (spec_.kind != ConnKind::Auto) throw ValueError("converge needs an auto-associative connection, not '" + name() + "'");
    ++stats_.activations;
    const int id = target_->state_id();
    target_->set_state_id(attractors_.contains(id) ? id : kJunk);
    return 1;
}

int Connection::sym_pattern_id(int state) const {
    const uint64_t key = make_key(&state, 1, -1);
    if (spec_.kind == ConnKind::Compare) {
        const int* id = ids_.find(key);
        return id ? *id : -1;
    }
    const SymEntry* e = table_.find(key);
    return e ? e->id : -1;
}

void Connection::sym_flash(const std::vector<std::vector<int>>& keys, const std::vector<int>& targets,
                           const std::vector<int>& ctx) {
    const std::string where = "flash into '" + name() + "'";
    if (keys.size() != targets.size() || (!ctx.empty() && ctx.size() != keys.size()))
        throw ShapeError(where + ": keys, targets and contexts differ in number");
    if (spec_.kind == ConnKind::Compare || spec_.kind == ConnKind::Copy)
        throw ValueError(where + ": only hetero and auto connections learn in batches");
    const std::size_t n = sources_.size();
    if (seen_.size() != n) seen_.resize(n);
    for (std::size_t p = 0; p < keys.size(); ++p) {
        if (keys[p].size() != n)
            throw ShapeError(where + ": key " + std::to_string(p) + " has " + std::to_string(keys[p].size()) +
                             " ids for " + std::to_string(n) + " sources");
        const int c = ctx.empty() ? -1 : ctx[p];
        const uint64_t key = make_key(keys[p].data(), n, c);
        for (std::size_t i = 0; i < n; ++i)
            if (keys[p][i] != kAbsent) seen_[i].insert(keys[p][i]);
        if (spec_.kind == ConnKind::Auto) attractors_.insert(targets[p]);
        sym_store(key, targets[p]);
        ++stats_.learnings;
    }
}

}  // namespace nc
