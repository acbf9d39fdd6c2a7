using System;

namespace VRProp
{
    /// <summary>A failed native call: the vrp_status code and the native library's own message.</summary>
    public class VRPropException : Exception
    {
        public int Status { get; private set; }
        public string StatusName { get; private set; }

        public VRPropException(int status, string statusName, string message)
            : base(statusName + ": " + message)
        {
            Status = status;
            StatusName = statusName;
        }
    }
}
