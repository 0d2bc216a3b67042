#pragma once

/*
 * Pixel format conversions (docs/protocol.md §4). They run on the consumer's thread, never in the USB
 * callback, allocate nothing and check only sizes. Layouts: depth is 640x480 raster order, packed
 * MSB-first 11 or 10 bits per pixel on the wire; colour is 8-bit Bayer GRBG (row 0: G R G R ...,
 * row 1: B G B G ...).
 */

#include <cstdint>
#include <span>

namespace facekiosk::driver {

/** \brief Unpack 11-bit MSB-first depth (`out.size()` pixels, a multiple of 8). \return 0 or -EINVAL (sizes) */
[[nodiscard]] int unpackDepth11(std::span<const uint8_t> packed, std::span<uint16_t> out);
/** \brief Unpack 10-bit MSB-first depth or IR (`out.size()` a multiple of 4). \return 0 or -EINVAL */
[[nodiscard]] int unpackDepth10(std::span<const uint8_t> packed, std::span<uint16_t> out);
/** \brief Inverse of unpackDepth11 (emulator side); values are masked to 11 bits. \return 0 or -EINVAL */
[[nodiscard]] int packDepth11(std::span<const uint16_t> values, std::span<uint8_t> packed);
/** \brief Inverse of unpackDepth10; values are masked to 10 bits. \return 0 or -EINVAL */
[[nodiscard]] int packDepth10(std::span<const uint16_t> values, std::span<uint8_t> packed);

/**
 * \brief Demosaic GRBG Bayer to RGB888 (OpenCV bilinear, cv::cvtColor).
 * \param width,height even, at least 2; `rgb` holds width*height*3 bytes
 * \return 0 or -EINVAL
 */
[[nodiscard]] int bayerGrbgToRgb(std::span<const uint8_t> bayer, std::span<uint8_t> rgb, int width, int height);

/**
 * \brief Mosaic RGB888 to GRBG: each pixel keeps the channel of its colour site (G at (even,even) and
 * (odd,odd), R at (even row, odd column), B at (odd row, even column)). For the emulator.
 * \return 0 or -EINVAL
 */
[[nodiscard]] int rgbToBayerGrbg(std::span<const uint8_t> rgb, std::span<uint8_t> bayer, int width, int height);

} /* namespace facekiosk::driver */
