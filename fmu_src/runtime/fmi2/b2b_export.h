/*
 * B2B_EXPORT marks the run time's library entry points (b2b_*) that the shared library exports next to
 * the fmi2* functions. The library is built with -fvisibility=hidden, so nothing else is exported.
 * B2B_STATIC_BUILD (defined by a build that links the run time statically) makes it empty.
 *
 * Layer: none; unused. No file of the run time includes this header and nothing uses B2B_EXPORT or
 * B2B_STATIC_BUILD: the model's entry points are exported by B2B_API (model/b2b_model.h) and the fmi2 and fmi3
 * functions by the FMI headers' own macros. It is still shipped: the FMU's sources/ holds every .c and .h of
 * model/, cosim/ and fmi2/ (b2b_planetary.runtime.runtime_build.sources), and b2b_export.platforms.FMI3_GLUE names
 * it for FMI 3.0. May use: nothing (the preprocessor only).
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
