// Storage for the large per-bond and per-particle arrays.
//
// Two things matter for arrays of hundreds of megabytes: resize() must not
// write every element before the real values are written (a value-initialised
// resize is a serial pass over the whole array), and the first touch of each
// page must be cheap. On virtual machines a 4 KiB page fault costs several
// microseconds; 1 GiB of bond arrays then takes seconds to touch. Blocks of
// 2 MiB or more are therefore aligned to 2 MiB and offered to the kernel for
// transparent huge pages (madvise; a no-op where THP is off). Huge pages also
// cut TLB misses in the bond kernel.
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <utility>
#include <vector>

namespace peridyn::detail {

template <class T>
struct BigArrayAllocator {
    using value_type = T;
    static constexpr std::size_t huge_page = std::size_t(2) << 20;

    BigArrayAllocator() noexcept = default;
    template <class U>
    BigArrayAllocator(const BigArrayAllocator<U>&) noexcept {}

    T* allocate(std::size_t n) {
        const std::size_t bytes = n * sizeof(T);
        if (bytes < huge_page) return std::allocator<T>().allocate(n);
        const std::size_t rounded = (bytes + huge_page - 1) / huge_page * huge_page;
        void* p = std::aligned_alloc(huge_page, rounded);
        if (!p) throw std::bad_alloc();
        madvise(p, rounded, MADV_HUGEPAGE);
        return static_cast<T*>(p);
    }
    void deallocate(T* p, std::size_t n) noexcept {
        if (n * sizeof(T) < huge_page)
            std::allocator<T>().deallocate(p, n);
        else
            std::free(p);
    }
    // resize(n) default-initialises: trivial types are left unwritten.
    template <class U>
    void construct(U* p) noexcept(noexcept(::new (static_cast<void*>(p)) U)) {
        ::new (static_cast<void*>(p)) U;
    }
    template <class U, class... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
    template <class U>
    bool operator==(const BigArrayAllocator<U>&) const noexcept {
        return true;
    }
};

template <class T>
using BigVector = std::vector<T, BigArrayAllocator<T>>;

// Returns to the system the whole huge pages among the first `count` elements
// of v, which the caller will not read again (they read back as zero). A
// no-op for buffers that did not come from the huge-page path. Lets a large
// array be copied into another while the peak memory stays near one copy.
template <class T>
void release_prefix(BigVector<T>& v, std::size_t count) {
    constexpr std::size_t page = BigArrayAllocator<T>::huge_page;
    auto* base = reinterpret_cast<unsigned char*>(v.data());
    if (reinterpret_cast<std::uintptr_t>(base) % page != 0 || v.capacity() * sizeof(T) < page)
        return;
    const std::size_t bytes = count * sizeof(T) / page * page;
    if (bytes > 0) madvise(base, bytes, MADV_DONTNEED);
}

}  // namespace peridyn::detail
