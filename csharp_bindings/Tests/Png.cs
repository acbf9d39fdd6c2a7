using System;
using System.IO;
using System.IO.Compression;

namespace VRProp.Tests
{
    /// <summary>
    /// Test-only PNG reader for the golden frames: 8-bit RGB and 16-bit grey, not interlaced (what
    /// OpenCV writes). Enough to feed the tracker real pixels without an imaging library.
    /// </summary>
    internal sealed class Png
    {
        internal int Width, Height, BitDepth, Channels;
        internal byte[] Pixels;   // rows of Width x Channels samples, 16-bit samples big-endian as stored

        internal static Png Read(string path)
        {
            byte[] file = File.ReadAllBytes(path);
            var png = new Png();
            var idat = new MemoryStream();
            int colourType = -1;
            for (int at = 8; at + 8 <= file.Length;)
            {
                int length = BigEndian32(file, at);
                string type = System.Text.Encoding.ASCII.GetString(file, at + 4, 4);
                if (type == "IHDR")
                {
                    png.Width = BigEndian32(file, at + 8);
                    png.Height = BigEndian32(file, at + 12);
                    png.BitDepth = file[at + 16];
                    colourType = file[at + 17];
                    if (file[at + 20] != 0) throw new NotSupportedException(path + ": interlaced PNG");
                }
                else if (type == "IDAT") idat.Write(file, at + 8, length);
                else if (type == "IEND") break;
                at += 12 + length;
            }
            png.Channels = colourType == 2 ? 3 : colourType == 0 ? 1 : -1;
            if (png.Channels < 0) throw new NotSupportedException(path + ": colour type " + colourType);
            int bpp = png.Channels * png.BitDepth / 8, rowBytes = png.Width * bpp;
            byte[] raw = Inflate(idat.ToArray(), (rowBytes + 1) * png.Height);
            png.Pixels = Unfilter(raw, rowBytes, png.Height, bpp);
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

        private static byte[] Inflate(byte[] zlib, int size)
        {
            var output = new byte[size];
            using (var z = new DeflateStream(new MemoryStream(zlib, 2, zlib.Length - 2), CompressionMode.Decompress))
            {
                int read = 0, n;
                while (read < size && (n = z.Read(output, read, size - read)) > 0) read += n;
                if (read != size) throw new InvalidDataException("PNG data ends early");
            }
            return output;
        }

        private static byte[] Unfilter(byte[] raw, int rowBytes, int height, int bpp)
        {
            var pixels = new byte[rowBytes * height];
            for (int y = 0; y < height; y++)
            {
                int filter = raw[y * (rowBytes + 1)], src = y * (rowBytes + 1) + 1, dst = y * rowBytes, prev = dst - rowBytes;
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
