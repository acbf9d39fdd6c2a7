using System;
using System.IO;
using System.IO.Compression;

namespace VRProp.Frames
{
    /// <summary>
    /// The PNGs of the sequence format: 8-bit RGB colour and 16-bit grey depth, not interlaced (what
    /// OpenCV writes). Enough to feed the tracker recorded pixels without an imaging library (Mono
    /// and Unity have none that reads 16-bit grey). A file it cannot read is an InvalidDataException
    /// naming the file.
    /// </summary>
    internal sealed class Png
    {
        internal int Width, Height, BitDepth, Channels;
        internal byte[] Pixels;   // rows of Width x Channels samples, 16-bit samples big-endian as stored

        private const int MaxSide = 16384;  // larger than any depth camera; bounds what a bad header can make us allocate
        private static readonly byte[] Signature = { 137, 80, 78, 71, 13, 10, 26, 10 };

        internal static Png Read(string path)
        {
            try { return Decode(File.ReadAllBytes(path), path); }
            catch (InvalidDataException) { throw; }
            catch (Exception e) when (e is IOException || e is UnauthorizedAccessException || e is NotSupportedException)
            {
                throw new InvalidDataException(path + ": " + e.Message, e);
            }
        }

        private static Png Decode(byte[] file, string path)
        {
            for (int i = 0; i < Signature.Length; i++)
                if (file.Length <= i || file[i] != Signature[i]) throw new InvalidDataException(path + ": not a PNG file");
            var png = new Png();
            var idat = new MemoryStream();
            int colourType = -1;
            for (int at = 8; at + 8 <= file.Length;)
            {
                int length = BigEndian32(file, at);
                if (length < 0 || at + 12L + length > file.Length) throw new InvalidDataException(path + ": a chunk runs past the end of the file");
                string type = System.Text.Encoding.ASCII.GetString(file, at + 4, 4);
                if (type == "IHDR")
                {
                    png.Width = BigEndian32(file, at + 8);
                    png.Height = BigEndian32(file, at + 12);
                    png.BitDepth = file[at + 16];
                    colourType = file[at + 17];
                    if (length < 13) throw new InvalidDataException(path + ": short IHDR chunk");
                    if (file[at + 20] != 0) throw new InvalidDataException(path + ": interlaced PNG");
                    if (png.Width < 1 || png.Height < 1 || png.Width > MaxSide || png.Height > MaxSide)
                        throw new InvalidDataException(path + ": " + png.Width + "x" + png.Height + " pixels");
                }
                else if (type == "IDAT") idat.Write(file, at + 8, length);
                else if (type == "IEND") break;
                at += 12 + length;
            }
            png.Channels = colourType == 2 ? 3 : colourType == 0 ? 1 : -1;
            if (png.Channels < 0) throw new InvalidDataException(path + ": colour type " + colourType + " (RGB or grey expected)");
            if (png.BitDepth != 8 && png.BitDepth != 16) throw new InvalidDataException(path + ": bit depth " + png.BitDepth + " (8 or 16 expected)");
            int bpp = png.Channels * png.BitDepth / 8, rowBytes = png.Width * bpp;
            if (idat.Length < 2) throw new InvalidDataException(path + ": no image data");
            byte[] raw = Inflate(idat.ToArray(), (rowBytes + 1) * png.Height, path);
            png.Pixels = Unfilter(raw, rowBytes, png.Height, bpp, path);
            return png;
        }

        /// <summary>16-bit grey samples as ushorts.</summary>
        internal ushort[] Samples16()
        {
            var out16 = new ushort[Width * Height];
            for (int i = 0; i < out16.Length; i++) out16[i] = (ushort)((Pixels[2 * i] << 8) | Pixels[2 * i + 1]);
            return out16;
        }

        private static int BigEndian32(byte[] b, int at) { return (b[at] << 24) | (b[at + 1] << 16) | (b[at + 2] << 8) | b[at + 3]; }

        private static byte[] Inflate(byte[] zlib, int size, string path)
        {
            var output = new byte[size];
            int read = 0, n;
            try
            {
                using (var z = new DeflateStream(new MemoryStream(zlib, 2, zlib.Length - 2), CompressionMode.Decompress))
                    while (read < size && (n = z.Read(output, read, size - read)) > 0) read += n;
            }
            catch (InvalidDataException e)
            {
                throw new InvalidDataException(path + ": image data is corrupt (" + e.Message + ")", e);
            }
            if (read != size) throw new InvalidDataException(path + ": image data ends early");
            return output;
        }

        private static byte[] Unfilter(byte[] raw, int rowBytes, int height, int bpp, string path)
        {
            var pixels = new byte[rowBytes * height];
            for (int y = 0; y < height; y++)
            {
                int filter = raw[y * (rowBytes + 1)], src = y * (rowBytes + 1) + 1, dst = y * rowBytes, prev = dst - rowBytes;
                if (filter > 4) throw new InvalidDataException(path + ": row " + y + " has filter type " + filter);
                for (int x = 0; x < rowBytes; x++)
                {
                    int a = x >= bpp ? pixels[dst + x - bpp] : 0, b = y > 0 ? pixels[prev + x] : 0;
                    int c = x >= bpp && y > 0 ? pixels[prev + x - bpp] : 0, v = raw[src + x];
                    switch (filter)
                    {
                        case 1: v += a; break;
                        case 2: v += b; break;
                        case 3: v += (a + b) / 2; break;
                        case 4: v += Paeth(a, b, c); break;
                    }
                    pixels[dst + x] = (byte)v;
                }
            }
            return pixels;
        }

        private static int Paeth(int a, int b, int c)
        {
            int p = a + b - c, pa = Math.Abs(p - a), pb = Math.Abs(p - b), pc = Math.Abs(p - c);
            return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
        }
    }
}
