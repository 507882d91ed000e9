// A small, safe pickle interpreter (private to reference/io). It understands the data opcodes of
// protocols 2-4 and builds plain values; it never imports or calls anything. The three opcodes that
// would run code in Python (GLOBAL/STACK_GLOBAL, REDUCE, BINPERSID) and BUILD are delegated to a
// PickleHooks object, which decides what is allowed (see checkpoint_torch.cpp).
#pragma once
#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace offnet::pickle {

enum class Kind { None, Bool, Int, Float, String, Bytes, Tuple, List, Dict, Global, Object };

const char* kind_name(Kind k);

// Values live in an Arena owned by the reader and refer to each other by raw pointer, so that
// cycles and deep nesting (possible in a hostile file) cannot cause leaks or recursive destructors.
struct Value {
    Kind kind = Kind::None;
    bool boolean = false;
    int64_t integer = 0;
    double real = 0.0;
    std::string text;                                // String, Bytes; Global: module
    std::string name;                                // Global: attribute name; Object: type tag
    std::vector<Value*> items;                       // Tuple, List
    std::vector<std::pair<Value*, Value*>> entries;  // Dict, in insertion order
    size_t object_index = 0;                         // Object: index into the hooks' own table

    bool is(Kind k) const { return kind == k; }
    // Dict lookup by string key; nullptr when absent (or not a dict).
    Value* find(const std::string& key) const;
};

class Arena {
public:
    Value* make(Kind kind);
    Value* make_int(int64_t v);
    Value* make_string(std::string s);
    size_t size() const { return values_.size(); }

private:
    std::deque<Value> values_;  // stable addresses, one allocation per block of values
};

class PickleHooks {
public:
    virtual ~PickleHooks() = default;
    // GLOBAL / STACK_GLOBAL: return the value standing for `module.name`, or throw to refuse it.
    virtual Value* global(Arena& arena, const std::string& module, const std::string& name) = 0;
    // REDUCE: `callable(*args)`, where callable came from global(); throw to refuse.
    virtual Value* reduce(Arena& arena, Value* callable, Value* args) = 0;
    // BINPERSID: resolve a persistent id (torch uses it for tensor storages).
    virtual Value* persistent_load(Arena& arena, Value* pid) = 0;
    // BUILD: set `state` on `object` (e.g. the _metadata attribute of a state_dict); throw to refuse.
    virtual void build(Value* object, Value* state) = 0;
};

// Runs the pickle program in `bytes` and returns the value left by STOP. `where` names the source
// (e.g. "ckpt.pth: archive/data.pkl") in every error message. The returned pointer lives in `arena`.
Value* read_pickle(const std::string& bytes, PickleHooks& hooks, Arena& arena, const std::string& where);
// The same for one pickle of several stored back to back (legacy torch.save files): it starts at byte
// `pos` of `bytes` and leaves `pos` just past its STOP. Error offsets count from the start of `bytes`.
Value* read_pickle(const std::string& bytes, size_t& pos, PickleHooks& hooks, Arena& arena, const std::string& where);

}  // namespace offnet::pickle
