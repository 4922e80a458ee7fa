/* bcryptprimitives.dll for Debian's Wine 8, which lacks it: Rust's std (since 1.78) imports
 * ProcessPrng from it for its hash seeds; Windows 10 and later have it. Only the Wine tests
 * use this, placed beside the test programs; the FMUs never ship it. ProcessPrng is
 * documented never to fail; RtlGenRandom (advapi32's SystemFunction036) does the work. */
#include <windows.h>

BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length);

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length)
{
    while (length > 0) {
        ULONG chunk = length > 0x10000000 ? 0x10000000 : (ULONG)length;
        if (!SystemFunction036(data, chunk))
            return FALSE;
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
