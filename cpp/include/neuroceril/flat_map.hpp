// Flat open-addressing hash tables for the engine's hot lookups.
//
// The symbolic tables (a connection's learned associations, its pattern ids, the ids
// each source has seen) are looked up several times a timestep and grow with the run.
// std::unordered_map keeps one heap node per entry behind a bucket array, so a lookup
// is two or three dependent cache misses once the table outgrows the cache, and every
// insert is a malloc. These keep (key, value) pairs in one array of a power-of-two
// capacity with linear probing: a lookup is one miss, usually followed by hits in the
// same cache line, and inserting allocates only when the table doubles. No erase: the
// engine only adds to these tables and restores whole copies (freeze / clear).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace nc {

// Map from 64-bit keys to V (a small trivially copyable value). Key 0 marks a free
// slot; a real key 0 is kept apart, so every key is allowed.
template <class V>
class FlatMap {
public:
    FlatMap() = default;

    std::size_t size() const { return size_ + (has_zero_ ? 1 : 0); }
    bool empty() const { return size() == 0; }
    // Bytes held (the slot array), for memory accounting.
    std::size_t bytes() const { return slots_.capacity() * sizeof(Slot); }

    // The value of key, or null.
    const V* find(uint64_t key) const {
        if (key == 0) return has_zero_ ? &zero_value_ : nullptr;
        if (slots_.empty()) return nullptr;
        for (std::size_t h = slot_of(key);; h = (h + 1) & mask_) {
            const Slot& s = slots_[h];
            if (s.key == key) return &s.value;
            if (s.key == 0) return nullptr;
        }
    }
    V* find(uint64_t key) { return const_cast<V*>(static_cast<const FlatMap&>(*this).find(key)); }
    bool contains(uint64_t key) const { return find(key) != nullptr; }

    // Inserts key -> value if key is absent. Returns the stored value and whether it
    // was inserted (an existing value is left as it is, as std::unordered_map::emplace).
    std::pair<V*, bool> emplace(uint64_t key, const V& value) {
        if (key == 0) {
            if (has_zero_) return {&zero_value_, false};
            has_zero_ = true;
            zero_value_ = value;
            return {&zero_value_, true};
        }
        if ((size_ + 1) * 8 > slots_.size() * 5) grow();  // load factor <= 5/8
        for (std::size_t h = slot_of(key);; h = (h + 1) & mask_) {
            Slot& s = slots_[h];
            if (s.key == key) return {&s.value, false};
            if (s.key == 0) {
                s.key = key;
                s.value = value;
                ++size_;
                return {&s.value, true};
            }
        }
    }
    // The value of key, default-constructed first if absent.
    V& operator[](uint64_t key) { return *emplace(key, V{}).first; }

    void clear() {
        slots_.clear();
        slots_.shrink_to_fit();
        mask_ = 0;
        shift_ = 64;
        size_ = 0;
        has_zero_ = false;
    }
    void reserve(std::size_t n) {
        while (n * 8 > slots_.size() * 5) grow();
    }

private:
    struct Slot {
        uint64_t key = 0;
        V value{};
    };
    // Fibonacci hashing: the top bits of key * 2^64/phi. Keys that are already hashes
    // stay spread; small dense ids (symbol ids, sizes) are spread too.
    std::size_t slot_of(uint64_t key) const {
        return static_cast<std::size_t>((key * 0x9e3779b97f4a7c15ULL) >> shift_);
    }
    void grow() {
        std::vector<Slot> old = std::move(slots_);
        const std::size_t cap = old.empty() ? 16 : old.size() * 2;
        slots_.assign(cap, Slot{});
        mask_ = cap - 1;
        shift_ = 64;
        for (std::size_t c = cap; c > 1; c >>= 1) --shift_;
        for (const Slot& s : old) {
            if (s.key == 0) continue;
            std::size_t h = slot_of(s.key);
            while (slots_[h].key != 0) h = (h + 1) & mask_;
            slots_[h] = s;
        }
    }

    std::vector<Slot> slots_;
    std::size_t mask_ = 0;
    int shift_ = 64;
    std::size_t size_ = 0;  // keys in slots_ (key 0 apart)
    bool has_zero_ = false;
    V zero_value_{};
};

// Set of ints (symbol ids, spectrum sizes) on the same table.
class FlatIntSet {
public:
    bool insert(long long v) { return map_.emplace(key(v), 1).second; }
    bool contains(long long v) const { return map_.contains(key(v)); }
    std::size_t count(long long v) const { return contains(v) ? 1 : 0; }
    std::size_t size() const { return map_.size(); }
    std::size_t bytes() const { return map_.bytes(); }
    void clear() { map_.clear(); }

private:
    static uint64_t key(long long v) { return static_cast<uint64_t>(v); }
    FlatMap<uint8_t> map_;
};

// Set of symbolic state ids, one bit per id. The ids a connection sees are dense
// ranges: code book indices from 0, and runtime ids (memories made during the run)
// numbered from kSplit in the order they were made, so a bit vector for each range
// holds the ids a long run adds in consecutive words, where the ids it asks about
// most, the recent ones, share cache lines; a hash set spreads them over a table that
// outgrows the caches. Other ids (the negative markers) are kept apart.
class IdSet {
public:
    static constexpr int kSplit = 1 << 24;  // = kRuntimeBase (checked in connection.hpp)

    bool insert(int v) {
        if (v < 0) {
            if (contains(v)) return false;
            other_.push_back(v);
            ++size_;
            return true;
        }
        std::vector<uint64_t>& bits = v < kSplit ? low_ : high_;
        const std::size_t i = static_cast<std::size_t>(v < kSplit ? v : v - kSplit);
        if (i / 64 >= bits.size()) bits.resize(std::max(i / 64 + 1, bits.size() * 2), 0);
        uint64_t& w = bits[i / 64];
        const uint64_t bit = uint64_t{1} << (i % 64);
        if (w & bit) return false;
        w |= bit;
        ++size_;
        return true;
    }
    bool contains(int v) const {
        if (v < 0) return std::find(other_.begin(), other_.end(), v) != other_.end();
        const std::vector<uint64_t>& bits = v < kSplit ? low_ : high_;
        const std::size_t i = static_cast<std::size_t>(v < kSplit ? v : v - kSplit);
        return i / 64 < bits.size() && (bits[i / 64] >> (i % 64) & 1);
    }
    std::size_t size() const { return size_; }
    void clear() { *this = IdSet(); }

private:
    std::vector<uint64_t> low_, high_;
    std::vector<int> other_;
    std::size_t size_ = 0;
};

}  // namespace nc
