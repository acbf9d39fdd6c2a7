using System;

namespace VRProp.Transport
{
    /// <summary>
    /// Marks static methods that native code calls back. IL2CPP and Mono AOT recognise the attribute
    /// by this name and generate a native entry point for the method.
    /// </summary>
    [AttributeUsage(AttributeTargets.Method)]
    public sealed class MonoPInvokeCallbackAttribute : Attribute
    {
        public MonoPInvokeCallbackAttribute(Type delegateType) { DelegateType = delegateType; }
        public Type DelegateType { get; private set; }
    }
}
