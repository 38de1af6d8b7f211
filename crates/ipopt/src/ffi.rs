//! The part of IPOPT's C interface (`coin/IpStdCInterface.h`, IPOPT 3.11) that this crate uses,
//! loaded at run time with `dlopen`/`dlsym`.
//!
//! Types follow the header: `Number = double`, `Index = Int = int`, `Bool = int` (IPOPT 3.11 and
//! 3.12; 3.14 changed `Bool` to C `bool`, which is why only the 3.11 soname is opened).

use std::ffi::{CStr, CString, c_char, c_int, c_void};

use crate::IpoptError;

/// `Number` in the header.
pub(crate) type Number = f64;
/// `Index` in the header.
pub(crate) type Index = c_int;
/// `Bool` in the header (an `int` in 3.11).
pub(crate) type Bool = c_int;
/// `IpoptProblem` (an opaque pointer).
pub(crate) type Problem = *mut c_void;

pub(crate) const TRUE: Bool = 1;
pub(crate) const FALSE: Bool = 0;

pub(crate) type EvalF =
    unsafe extern "C" fn(Index, *mut Number, Bool, *mut Number, *mut c_void) -> Bool;
pub(crate) type EvalGradF =
    unsafe extern "C" fn(Index, *mut Number, Bool, *mut Number, *mut c_void) -> Bool;
pub(crate) type EvalG =
    unsafe extern "C" fn(Index, *mut Number, Bool, Index, *mut Number, *mut c_void) -> Bool;
pub(crate) type EvalJacG = unsafe extern "C" fn(
    Index,
    *mut Number,
    Bool,
    Index,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    *mut c_void,
) -> Bool;
pub(crate) type EvalH = unsafe extern "C" fn(
    Index,
    *mut Number,
    Bool,
    Number,
    Index,
    *mut Number,
    Bool,
    Index,
    *mut Index,
    *mut Index,
    *mut Number,
    *mut c_void,
) -> Bool;
pub(crate) type IntermediateCb = unsafe extern "C" fn(
    Index,
    Index,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Number,
    Index,
    *mut c_void,
) -> Bool;

type CreateFn = unsafe extern "C" fn(
    Index,
    *mut Number,
    *mut Number,
    Index,
    *mut Number,
    *mut Number,
    Index,
    Index,
    Index,
    EvalF,
    EvalG,
    EvalGradF,
    EvalJacG,
    EvalH,
) -> Problem;
type FreeFn = unsafe extern "C" fn(Problem);
type AddStrFn = unsafe extern "C" fn(Problem, *mut c_char, *mut c_char) -> Bool;
type AddNumFn = unsafe extern "C" fn(Problem, *mut c_char, Number) -> Bool;
type AddIntFn = unsafe extern "C" fn(Problem, *mut c_char, c_int) -> Bool;
type OpenOutputFn = unsafe extern "C" fn(Problem, *mut c_char, c_int) -> Bool;
type SetIntermediateFn = unsafe extern "C" fn(Problem, Option<IntermediateCb>) -> Bool;
type SolveFn = unsafe extern "C" fn(
    Problem,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut Number,
    *mut c_void,
) -> c_int;

/// The resolved entry points. The library handle is never closed (IPOPT is C++ with static
/// state; unloading it is not worth the risk), so the pointers stay valid for the process.
pub(crate) struct Api {
    pub create: CreateFn,
    pub free: FreeFn,
    pub add_str: AddStrFn,
    pub add_num: AddNumFn,
    pub add_int: AddIntFn,
    pub open_output_file: OpenOutputFn,
    pub set_intermediate: SetIntermediateFn,
    pub solve: SolveFn,
}

fn dl_error() -> String {
    // SAFETY: dlerror returns NULL or a pointer to a NUL-terminated string owned by libc,
    // valid until the next dl* call on this thread; it is copied at once.
    unsafe {
        let e = libc::dlerror();
        if e.is_null() {
            "unknown dlopen error".into()
        } else {
            CStr::from_ptr(e).to_string_lossy().into_owned()
        }
    }
}

impl Api {
    /// Opens `library` (a file name searched the usual way, or a path) and resolves the symbols.
    pub(crate) fn load(library: &str) -> Result<Api, IpoptError> {
        let name = CString::new(library).map_err(|_| IpoptError::NotInstalled {
            library: library.into(),
            detail: "the library name contains a NUL byte".into(),
        })?;
        // SAFETY: `name` is a valid NUL-terminated string. Loading runs the library's static
        // initializers (IPOPT, MUMPS, BLAS), which is what using it requires anyway.
        let handle = unsafe { libc::dlopen(name.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
        if handle.is_null() {
            return Err(IpoptError::NotInstalled {
                library: library.into(),
                detail: dl_error(),
            });
        }
        let sym = |s: &CStr| -> Result<*mut c_void, IpoptError> {
            // SAFETY: `handle` is a live handle from dlopen (never closed), `s` NUL-terminated.
            let p = unsafe { libc::dlsym(handle, s.as_ptr()) };
            if p.is_null() {
                Err(IpoptError::NotInstalled {
                    library: library.into(),
                    detail: format!(
                        "symbol {} not found ({}): not IPOPT's C interface?",
                        s.to_string_lossy(),
                        dl_error()
                    ),
                })
            } else {
                Ok(p)
            }
        };
        let create = sym(c"CreateIpoptProblem")?;
        let free = sym(c"FreeIpoptProblem")?;
        let add_str = sym(c"AddIpoptStrOption")?;
        let add_num = sym(c"AddIpoptNumOption")?;
        let add_int = sym(c"AddIpoptIntOption")?;
        let open_output_file = sym(c"OpenIpoptOutputFile")?;
        let set_intermediate = sym(c"SetIntermediateCallback")?;
        let solve = sym(c"IpoptSolve")?;
        // SAFETY: each pointer is the address of the function of that name in IPOPT's C
        // interface, whose signature in IpStdCInterface.h (3.11) is the one transmuted to.
        unsafe {
            Ok(Api {
                create: std::mem::transmute::<*mut c_void, CreateFn>(create),
                free: std::mem::transmute::<*mut c_void, FreeFn>(free),
                add_str: std::mem::transmute::<*mut c_void, AddStrFn>(add_str),
                add_num: std::mem::transmute::<*mut c_void, AddNumFn>(add_num),
                add_int: std::mem::transmute::<*mut c_void, AddIntFn>(add_int),
                open_output_file: std::mem::transmute::<*mut c_void, OpenOutputFn>(
                    open_output_file,
                ),
                set_intermediate: std::mem::transmute::<*mut c_void, SetIntermediateFn>(
                    set_intermediate,
                ),
                solve: std::mem::transmute::<*mut c_void, SolveFn>(solve),
            })
        }
    }
}
