//! meniscus-cvt (work in progress).
