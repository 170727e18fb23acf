/*
 * B2B_EXPORT marks the run time's library entry points (b2b_*) that the shared library exports next to
 * the fmi2* functions. The library is built with -fvisibility=hidden, so nothing else is exported.
 * B2B_STATIC_BUILD (defined by a build that links the run time statically) makes it empty.
 */
#ifndef B2B_EXPORT_H
#define B2B_EXPORT_H

#if defined(B2B_STATIC_BUILD)
#define B2B_EXPORT
#elif defined(_WIN32) || defined(__CYGWIN__)
#define B2B_EXPORT __declspec(dllexport)
#elif defined(__GNUC__) && __GNUC__ >= 4
#define B2B_EXPORT __attribute__((visibility("default")))
#else
#define B2B_EXPORT
#endif

#endif
