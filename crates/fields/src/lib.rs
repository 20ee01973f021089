//! meniscus-fields (work in progress).
